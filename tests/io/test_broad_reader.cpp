// The BROAD reader: small HDF5 files written here (valid, and broken one way each) give the
// documented FlightLog or a FormatError naming the file, the dataset and the reason, with
// nothing printed by HDF5; a real trial reads with the values of its file when the data is
// present.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <hdf5.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "uavkf/io/broad.hpp"

namespace uavkf::io {
namespace test_broad_reader {

namespace fs = std::filesystem;

// Per process, so concurrent test runs do not share a directory.
fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("uavkf_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A four-sample trial at 100 Hz, with one thing changed per test.
struct Fixture {
  hsize_t gyr_cols = 3;
  hsize_t pos_rows = 4;
  bool with_mag = true;
  bool with_rate = true;
  const char* movement_true = "TRUE";  // the enum member name h5py writes for a bool
  hsize_t gyr_declared_rows = 0;       // > 0: imu_gyr declared this long and never written
  bool gyr_deflated = false;           // ... in deflated chunks (else contiguous)
};

// A dataset with an extent and no values written: HDF5 allocates nothing for it, so a file
// of a few KiB declares any number of rows.
void declare_matrix(hid_t file, const char* name, hsize_t rows, hsize_t cols, bool deflated) {
  const hsize_t dims[2] = {rows, cols};
  const hid_t space = H5Screate_simple(2, dims, nullptr);
  const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
  if (deflated) {
    const hsize_t chunk[2] = {1024, cols};
    H5Pset_chunk(plist, 2, chunk);
    H5Pset_deflate(plist, 4);
  }
  const hid_t d = H5Dcreate2(file, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, plist, H5P_DEFAULT);
  H5Dclose(d);
  H5Pclose(plist);
  H5Sclose(space);
}

void write_matrix(hid_t file, const char* name, hsize_t rows, hsize_t cols, double fill) {
  const hsize_t dims[2] = {rows, cols};
  const hid_t space = H5Screate_simple(2, dims, nullptr);
  const hid_t d = H5Dcreate2(file, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  std::vector<double> v(rows * cols, fill);
  if (std::string(name) == "opt_quat") {  // rows: identity, NaN (markers lost), identity, ...
    for (hsize_t r = 0; r < rows; ++r)
      for (hsize_t c = 0; c < cols; ++c) v[r * cols + c] = r == 1 ? NAN : (c == 0 ? 1.0 : 0.0);
  } else {
    for (hsize_t i = 0; i < v.size(); ++i) v[i] = fill + static_cast<double>(i);
  }
  H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Dclose(d);
  H5Sclose(space);
}

fs::path write_trial(const fs::path& file, const Fixture& f = {}) {
  const hid_t h = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f.gyr_declared_rows > 0)
    declare_matrix(h, "imu_gyr", f.gyr_declared_rows, 3, f.gyr_deflated);
  else
    write_matrix(h, "imu_gyr", 4, f.gyr_cols, 0.1);
  write_matrix(h, "imu_acc", 4, 3, 9.0);
  if (f.with_mag) write_matrix(h, "imu_mag", 4, 3, 20.0);
  write_matrix(h, "opt_quat", 4, 4, 0.0);
  write_matrix(h, "opt_pos", f.pos_rows, 3, 1.0);
  const hid_t boolean = H5Tenum_create(H5T_NATIVE_INT8);
  const signed char no = 0, yes = 1;
  H5Tenum_insert(boolean, "FALSE", &no);
  H5Tenum_insert(boolean, f.movement_true, &yes);
  const hsize_t n = 4;
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t d = H5Dcreate2(h, "movement", boolean, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const signed char movement[4] = {0, 1, 1, 0};
  H5Dwrite(d, boolean, H5S_ALL, H5S_ALL, H5P_DEFAULT, movement);
  H5Dclose(d);
  H5Tclose(boolean);
  if (f.with_rate) {
    const hid_t scalar = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(h, "sampling_rate", H5T_IEEE_F64LE, scalar, H5P_DEFAULT, H5P_DEFAULT);
    const double rate = 100.0;
    H5Awrite(a, H5T_NATIVE_DOUBLE, &rate);
    H5Aclose(a);
    H5Sclose(scalar);
  }
  H5Sclose(space);
  H5Fclose(h);
  return file;
}

// The FormatError message of reading `file`, and that HDF5 printed nothing meanwhile.
std::string error_of(const fs::path& file) {
  testing::internal::CaptureStderr();
  std::string what = "no error";
  try {
    read_broad_trial(file);
  } catch (const FormatError& e) {
    what = e.what();
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  return what;
}

TEST(BroadReader, AValidFileBecomesAFlightLogInNed) {
  const fs::path file = write_trial(fresh_dir("valid") / "07_test_trial.hdf5");
  const BroadTrial t = read_broad_trial(file);
  EXPECT_EQ(t.name, "07_test_trial");
  EXPECT_EQ(t.sampling_rate_hz, 100.0);
  EXPECT_EQ(t.log.source, file.string());
  EXPECT_EQ(t.movement, (std::vector<std::uint8_t>{0, 1, 1, 0}));
  ASSERT_EQ(t.log.imu.size(), 4u);
  ASSERT_EQ(t.log.mag.size(), 4u);
  ASSERT_EQ(t.log.truth.size(), 4u);
  const ImuSample& s = t.log.imu[2];
  EXPECT_DOUBLE_EQ(s.t_s, 0.02);
  EXPECT_DOUBLE_EQ(s.dt_s, 0.01);
  EXPECT_TRUE(s.gyro_radps.isApprox(Vec<3>(6.1, 7.1, 8.1)));  // row 2 of 0.1 + index
  EXPECT_EQ(s.accel_mps2, Vec<3>(15.0, 16.0, 17.0));
  EXPECT_TRUE(s.delta_angle_rad.isApprox(s.gyro_radps * 0.01));
  EXPECT_TRUE(s.delta_velocity_mps.isApprox(s.accel_mps2 * 0.01));
  EXPECT_TRUE(t.log.mag[0].field_b_gauss.isApprox(Vec<3>(0.20, 0.21, 0.22)));  // µT / 100
  // opt_quat identity: the body axes are east, north, up; in NED x_b = (0, 1, 0), z_b = −z_n.
  const TruthSample& r = t.log.truth[0];
  EXPECT_TRUE((r.q_nb * Vec<3>::UnitX()).isApprox(Vec<3>::UnitY()));
  EXPECT_TRUE((r.q_nb * Vec<3>::UnitZ()).isApprox(-Vec<3>::UnitZ()));
  EXPECT_EQ(r.p_n, Vec<3>(2.0, 1.0, -3.0));  // ENU (1, 2, 3) -> NED (2, 1, -3)
  EXPECT_TRUE(std::isnan(r.v_n.x()) && std::isnan(r.omega_b.y()) && std::isnan(r.specific_force_b.z()) &&
              std::isnan(r.wind_n.x()));
  EXPECT_TRUE(std::isnan(t.log.truth[1].q_nb.w()));  // markers lost
}

TEST(BroadReader, AMissingFileIsNamed) {
  const fs::path file = fresh_dir("missing") / "no_such_trial.hdf5";
  EXPECT_EQ(error_of(file), file.string() + ": no such file");
}

TEST(BroadReader, ANonHdf5FileIsNamed) {
  const fs::path file = fresh_dir("text") / "notes.hdf5";
  std::ofstream(file) << "this is not HDF5\n";
  EXPECT_EQ(error_of(file), file.string() + ": not an HDF5 file");
}

TEST(BroadReader, EachMalformedPartIsNamed) {
  const fs::path dir = fresh_dir("malformed");
  const auto error_with = [&](const char* name, Fixture f) {
    const fs::path file = write_trial(dir / name, f);
    return std::pair{file.string(), error_of(file)};
  };
  {
    const auto [file, what] = error_with("no_mag.hdf5", {.with_mag = false});
    EXPECT_EQ(what, file + ": dataset imu_mag: missing");
  }
  {
    const auto [file, what] = error_with("wide_gyr.hdf5", {.gyr_cols = 4});
    EXPECT_EQ(what, file + ": dataset imu_gyr: shape 4x4, expected Nx3");
  }
  {
    const auto [file, what] = error_with("short_pos.hdf5", {.pos_rows = 3});
    EXPECT_EQ(what, file + ": dataset opt_pos: 3 rows, expected 4 (as imu_gyr)");
  }
  {
    const auto [file, what] = error_with("no_rate.hdf5", {.with_rate = false});
    EXPECT_EQ(what, file + ": attribute sampling_rate: missing");
  }
  {
    const auto [file, what] = error_with("odd_enum.hdf5", {.movement_true = "MOVING"});
    EXPECT_EQ(what, file + ": dataset movement: not a FALSE/TRUE enum");
  }
}

// A dataset's buffer is sized from its declared extent: the extent is checked first, against
// the row limit and against what the file can hold, so a small file cannot ask for gigabytes.
TEST(BroadReader, GivenAnAbsurdDeclaredExtentThenTheReaderRefusesItBeforeAllocating) {
  const fs::path dir = fresh_dir("extent");
  {
    const fs::path file = write_trial(dir / "billion.hdf5", {.gyr_declared_rows = 1'000'000'000});
    EXPECT_LT(fs::file_size(file), 100'000u);
    EXPECT_EQ(error_of(file),
              file.string() +
                  ": dataset imu_gyr: 1000000000 rows declared, more than the reader's limit of 2000000");
  }
  {
    const fs::path file = write_trial(dir / "contiguous.hdf5", {.gyr_declared_rows = 1'000'000});
    EXPECT_EQ(error_of(file), file.string() +
                                  ": dataset imu_gyr: 1000000x3 values of 8 bytes declared (24000000 bytes), "
                                  "more than the file's " +
                                  std::to_string(fs::file_size(file)) + " bytes");
  }
  {
    const fs::path file =
        write_trial(dir / "deflated.hdf5", {.gyr_declared_rows = 1'000'000, .gyr_deflated = true});
    EXPECT_EQ(error_of(file), file.string() +
                                  ": dataset imu_gyr: 1000000x3 values of 8 bytes declared (24000000 bytes), "
                                  "more than its 0 stored bytes can hold deflated (at most 1032:1)");
  }
  fs::remove_all(dir);
}

// A flipped bit in a dataset's extent (a 4-row trial's first 4x3 dataspace, imu_gyr's, made to
// declare 2^40 + 4 rows; before the check: std::bad_alloc): a FormatError naming the file and
// the dataset, nothing printed.
TEST(BroadReader, GivenAFlippedBitInAnExtentThenTheErrorNamesTheFileAndDataset) {
  const fs::path file = write_trial(fresh_dir("bit_flip") / "flipped.hdf5");
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string dims_4x3("\x04\0\0\0\0\0\0\0\x03\0\0\0\0\0\0\0", 16);  // two little-endian uint64
  const std::size_t at = bytes.find(dims_4x3);
  ASSERT_NE(at, std::string::npos);
  bytes[at + 5] = 1;
  std::ofstream(file, std::ios::binary) << bytes;
  const std::string what = error_of(file);
  EXPECT_EQ(what,
            file.string() +
                ": dataset imu_gyr: 1099511627780 rows declared, more than the reader's limit of 2000000");
  fs::remove_all(file.parent_path());
}

TEST(BroadReader, ListsTrialsInNameOrder) {
  const fs::path dir = fresh_dir("list");
  for (const char* name : {"10_b.hdf5", "02_a.hdf5", "trials.json"}) std::ofstream(dir / name);
  fs::create_directory(dir / "baseline_results");
  EXPECT_EQ(list_broad_trials(dir), (std::vector<fs::path>{dir / "02_a.hdf5", dir / "10_b.hdf5"}));
  EXPECT_THROW(list_broad_trials(dir / "absent"), FormatError);
}

// The real trial 02, when ../shared/data/broad is present (values from its file).
TEST(BroadReader, ReadsTrial02) {
  const fs::path file = fs::path(UAVKF_BROAD_DIR) / "02_undisturbed_slow_rotation_B.hdf5";
  if (!fs::exists(file)) GTEST_SKIP() << "BROAD data not found at " << UAVKF_BROAD_DIR;
  const BroadTrial t = read_broad_trial(file);
  EXPECT_NEAR(t.sampling_rate_hz, 2000.0 / 7.0, 1e-9);  // 285.714 Hz
  ASSERT_EQ(t.log.imu.size(), 53240u);
  EXPECT_NEAR(t.log.imu[0].accel_mps2.z(), 9.85026113, 1e-8);
  EXPECT_NEAR(t.log.mag[0].field_b_gauss.y(), 0.161633417, 1e-9);
  EXPECT_TRUE(t.log.truth[0].p_n.isApprox(Vec<3>(-0.561913825, 0.094691647, -1.2236845), 1e-8));
  EXPECT_TRUE(std::isnan(t.log.truth[0].q_nb.w()));
  std::size_t moving = 0;
  for (std::uint8_t m : t.movement) moving += m;
  EXPECT_GT(moving, 30000u);
}

}  // namespace test_broad_reader
}  // namespace uavkf::io
