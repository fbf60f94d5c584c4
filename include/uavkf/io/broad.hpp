#pragma once
// BROAD trials (Laidig, Caruso, Cereatti, Seel, "BROAD — A Benchmark for Robust Inertial
// Orientation Estimation", Data 6(7):72, 2021; CC-BY-4.0): one HDF5 file per trial with the
// datasets imu_gyr, imu_acc, imu_mag (N×3), opt_quat (N×4, w x y z), opt_pos (N×3), movement
// (N, bool) and the attribute sampling_rate (Hz).
//
// The reader returns the same FlightLog the simulator writes, with sample k at t = k / rate:
//   imu    gyro (rad/s) and accel (m/s²) as recorded, dt = 1 / rate, deltas = value · dt;
//   mag    the field in gauss (the file's µT / 100);
//   truth  the optical reference: q_nb and p_n rotated from the file's ENU frame into NED;
//          NaN where the markers were lost. BROAD has no v_n, omega_b, specific_force_b or
//          wind_n: those are NaN in every sample.
// The body frame b is the IMU's own sensor frame (z up when the IMU lies flat), not FRD.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/io/error.hpp"

namespace uavkf::io {

struct BroadTrial {
  std::string name;                    ///< file name without ".hdf5", e.g. "02_undisturbed_slow_rotation_B"
  double sampling_rate_hz;             ///< the file's sampling_rate attribute
  FlightLog log;                       ///< source = the file path
  std::vector<std::uint8_t> movement;  ///< 1 for the samples the BROAD error metric counts
};

/// The most rows a trial's dataset may declare: 2·10⁶ rows are 1.9 h at BROAD's 285.7 Hz (the ten
/// trials in ../shared/data/broad are 48 000 to 59 000 rows, about 3 min) and need about 0.9 GB while read
/// (the datasets' buffers and the FlightLog). A dataset's buffer is sized from its declared extent, so the
/// extent is checked first: against this limit, and against what the file can hold (an
/// uncompressed dataset's bytes against the file's size, a deflated one's against 1032 times
/// its stored bytes, deflate's largest ratio).
inline constexpr std::size_t kBroadMaxRows = 2'000'000;

/// Reads one trial. Throws FormatError "FILE: reason" or "FILE: dataset NAME: reason" for a
/// missing, non-regular (io/input_file.hpp) or non-HDF5 file, a missing dataset or attribute, a
/// wrong shape or type, an extent over kBroadMaxRows or more than the file can hold, values in
/// other files (external or virtual storage), a failed read, or memory running out.
BroadTrial read_broad_trial(const std::filesystem::path& file);

/// The *.hdf5 files in `dir`, in name order (trial number first). FormatError if `dir` is not
/// a directory.
std::vector<std::filesystem::path> list_broad_trials(const std::filesystem::path& dir);

}  // namespace uavkf::io
