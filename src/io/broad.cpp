#include "uavkf/io/broad.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <numbers>
#include <stdexcept>
#include <string_view>

#include <hdf5.h>

#include "uavkf/io/input_file.hpp"

namespace uavkf::io {
namespace {

namespace fs = std::filesystem;

// An HDF5 identifier closed on scope exit.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle& operator=(Handle&&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// HDF5 prints its error stack to stderr by default; our errors are exceptions, so silence it
// while reading and give the caller's handler back afterwards.
class QuietHdf5Errors {
 public:
  QuietHdf5Errors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5Errors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5Errors(const QuietHdf5Errors&) = delete;
  QuietHdf5Errors& operator=(const QuietHdf5Errors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// zlib's deflate compresses by at most 1032:1, so the chunks it stores in S bytes hold at most
// 1032·S bytes (shuffle reorders bytes, fletcher32 adds a checksum: neither changes the bound).
constexpr hsize_t kDeflateMaxRatio = 1032;

class Reader {
 public:
  // `current`: the dataset being read, for the reader's boundary to name on bad_alloc.
  Reader(const fs::path& file, hid_t id, std::uintmax_t file_bytes, std::string& current)
      : file_(file.string()), id_(id), file_bytes_(file_bytes), current_(current) {}

  [[noreturn]] void fail(std::string_view dataset, const std::string& why) const {
    throw FormatError(file_ + ": dataset " + std::string(dataset) + ": " + why);
  }

  // The dataset's values in row-major order; `cols` = 0 asks for a vector (rank 1).
  std::vector<double> floats(const char* name, hsize_t cols, hsize_t& rows) const {
    const Handle d = open(name);
    const Handle type(H5Dget_type(d.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_FLOAT) fail(name, "not floating point");
    rows = extent(d, name, cols);
    check_size(d, type, name, rows, cols);
    std::vector<double> v(rows * std::max<hsize_t>(cols, 1));
    if (H5Dread(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      fail(name, "read failed");
    return v;
  }

  // A boolean vector: h5py's enum {FALSE = 0, TRUE = 1} over int8, or any integer type.
  std::vector<std::uint8_t> flags(const char* name, hsize_t& rows) const {
    const Handle d = open(name);
    const Handle type(H5Dget_type(d.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls != H5T_ENUM && cls != H5T_INTEGER) fail(name, "not boolean or integer");
    rows = extent(d, name, 0);
    check_size(d, type, name, rows, 0);
    std::vector<std::uint8_t> v(rows);
    if (cls == H5T_INTEGER) {
      std::vector<long long> raw(rows);
      if (H5Dread(d.get(), H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) < 0)
        fail(name, "read failed");
      std::transform(raw.begin(), raw.end(), v.begin(), [](long long x) { return x != 0; });
      return v;
    }
    // HDF5 converts enums by member name, so this fails for an enum that is not a boolean.
    const Handle mem(H5Tenum_create(H5T_NATIVE_UINT8), H5Tclose);
    const std::uint8_t no = 0, yes = 1;
    H5Tenum_insert(mem.get(), "FALSE", &no);
    H5Tenum_insert(mem.get(), "TRUE", &yes);
    if (H5Dread(d.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      fail(name, "not a FALSE/TRUE enum");
    return v;
  }

  double positive_scalar_attribute(const char* name) const {
    const std::string where = file_ + ": attribute " + name + ": ";
    if (H5Aexists(id_, name) <= 0) throw FormatError(where + "missing");
    const Handle a(H5Aopen(id_, name, H5P_DEFAULT), H5Aclose);
    const Handle space(H5Aget_space(a.get()), H5Sclose);
    const Handle type(H5Aget_type(a.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    if (!a.valid() || H5Sget_simple_extent_npoints(space.get()) != 1 ||
        (cls != H5T_FLOAT && cls != H5T_INTEGER))
      throw FormatError(where + "not a single number");
    double x = NAN;
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &x) < 0) throw FormatError(where + "read failed");
    if (!std::isfinite(x) || x <= 0.0) throw FormatError(where + "must be finite and > 0");
    return x;
  }

 private:
  Handle open(const char* name) const {
    current_ = name;
    if (H5Lexists(id_, name, H5P_DEFAULT) <= 0) fail(name, "missing");
    Handle d(H5Oopen(id_, name, H5P_DEFAULT), H5Oclose);
    if (!d.valid()) fail(name, "cannot open");
    if (H5Iget_type(d.get()) != H5I_DATASET) fail(name, "not a dataset");
    return d;
  }

  // Before a buffer is sized from the declared extent (a flipped bit can declare billions of
  // rows): the rows against kBroadMaxRows, and the bytes against what the file can hold. A
  // contiguous or compact dataset's values are in the file uncompressed; a chunked one's in
  // its stored chunks, deflated at most kDeflateMaxRatio times (other filters, e.g. szip or
  // scale-offset, have no such bound: the row limit alone holds for them).
  void check_size(const Handle& d, const Handle& type, const char* name, hsize_t rows, hsize_t cols) const {
    if (rows > kBroadMaxRows)
      fail(name, std::to_string(rows) + " rows declared, more than the reader's limit of " +
                     std::to_string(kBroadMaxRows));
    const hsize_t element = H5Tget_size(type.get());
    if (element == 0 || element > 16)
      fail(name, "values of " + std::to_string(element) + " bytes, expected at most 16");
    const hsize_t bytes = rows * std::max<hsize_t>(cols, 1) * element;
    const std::string declared =
        (cols > 0 ? std::to_string(rows) + "x" + std::to_string(cols) : std::to_string(rows)) +
        " values of " + std::to_string(element) + " bytes declared (" + std::to_string(bytes) + " bytes)";
    const Handle plist(H5Dget_create_plist(d.get()), H5Pclose);
    if (!plist.valid()) fail(name, "unreadable storage properties");
    if (H5Pget_external_count(plist.get()) != 0) fail(name, "stored in external files: not supported");
    switch (H5Pget_layout(plist.get())) {
      case H5D_CONTIGUOUS:
      case H5D_COMPACT:
        if (bytes > file_bytes_)
          fail(name, declared + ", more than the file's " + std::to_string(file_bytes_) + " bytes");
        return;
      case H5D_CHUNKED: {
        const int filters = H5Pget_nfilters(plist.get());
        if (filters < 0) fail(name, "unreadable filters");
        hsize_t ratio = 1;  // no filter: the chunks hold the values as they are
        for (int i = 0; i < filters; ++i) {
          unsigned flags = 0;
          std::size_t n_values = 0;
          const H5Z_filter_t id = H5Pget_filter2(plist.get(), static_cast<unsigned>(i), &flags, &n_values,
                                                 nullptr, 0, nullptr, nullptr);
          if (id == H5Z_FILTER_DEFLATE)
            ratio = kDeflateMaxRatio;
          else if (id != H5Z_FILTER_SHUFFLE && id != H5Z_FILTER_FLETCHER32)
            return;  // no bound known
        }
        const hsize_t stored = H5Dget_storage_size(d.get());
        if (bytes > ratio * stored)
          fail(name, declared + ", more than its " + std::to_string(stored) + " stored bytes can hold" +
                         (ratio > 1 ? " deflated (at most " + std::to_string(kDeflateMaxRatio) + ":1)" : ""));
        return;
      }
      case H5D_VIRTUAL:
        fail(name, "a virtual dataset (values in other files): not supported");
      default:
        fail(name, "unreadable storage layout");
    }
  }

  // Rows of an N×cols matrix (cols > 0) or of an N-vector (cols = 0).
  hsize_t extent(const Handle& d, const char* name, hsize_t cols) const {
    const Handle space(H5Dget_space(d.get()), H5Sclose);
    if (!space.valid()) fail(name, "unreadable dataspace");
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank == 1 || rank == 2) H5Sget_simple_extent_dims(space.get(), dims, nullptr);
    if (cols > 0 ? rank == 2 && dims[1] == cols : rank == 1) return dims[0];
    const std::string shape = rank == 1   ? std::to_string(dims[0])
                              : rank == 2 ? std::to_string(dims[0]) + "x" + std::to_string(dims[1])
                                          : "of rank " + std::to_string(rank);
    fail(name, "shape " + shape + ", expected " + (cols > 0 ? "Nx" + std::to_string(cols) : "N"));
  }

  std::string file_;
  hid_t id_;
  std::uintmax_t file_bytes_;
  std::string& current_;
};

Vec<3> row3(const std::vector<double>& m, std::size_t k) { return {m[3 * k], m[3 * k + 1], m[3 * k + 2]}; }

BroadTrial read_trial(const fs::path& file, std::string& current) {
  const std::string f = file.string();
  const std::uintmax_t file_bytes = check_regular_file(file);  // before HDF5 opens it (a FIFO blocks)
  if (H5Fis_hdf5(f.c_str()) <= 0) throw FormatError(f + ": not an HDF5 file");
  const Handle h(H5Fopen(f.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!h.valid()) throw FormatError(f + ": cannot open");
  const Reader r(file, h.get(), file_bytes, current);

  hsize_t n = 0, rows = 0;
  const std::vector<double> gyr = r.floats("imu_gyr", 3, n);
  if (n == 0) r.fail("imu_gyr", "no samples");
  const auto same_length = [&](const char* name) {
    if (rows != n)
      r.fail(name, std::to_string(rows) + " rows, expected " + std::to_string(n) + " (as imu_gyr)");
  };
  const std::vector<double> acc = r.floats("imu_acc", 3, rows);
  same_length("imu_acc");
  const std::vector<double> mag = r.floats("imu_mag", 3, rows);
  same_length("imu_mag");
  const std::vector<double> quat = r.floats("opt_quat", 4, rows);
  same_length("opt_quat");
  const std::vector<double> pos = r.floats("opt_pos", 3, rows);
  same_length("opt_pos");

  BroadTrial trial;
  trial.movement = r.flags("movement", rows);
  same_length("movement");
  trial.name = file.stem().string();
  current = "";
  trial.sampling_rate_hz = r.positive_scalar_attribute("sampling_rate");

  // ENU -> NED swaps x and y and negates z: a rotation by pi about (1, 1, 0)/sqrt(2).
  const Eigen::Quaterniond q_ned_enu(0.0, std::numbers::sqrt2 / 2, std::numbers::sqrt2 / 2, 0.0);
  const Vec<3> nan3 = Vec<3>::Constant(NAN);
  const double dt = 1.0 / trial.sampling_rate_hz;
  FlightLog& log = trial.log;
  log.source = f;
  log.imu.reserve(n);
  log.mag.reserve(n);
  log.truth.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    const Vec<3> w = row3(gyr, k), a = row3(acc, k);
    log.imu.push_back({.t_s = t,
                       .dt_s = dt,
                       .gyro_radps = w,
                       .accel_mps2 = a,
                       .delta_angle_rad = w * dt,
                       .delta_velocity_mps = a * dt});
    // Sampled with the IMU: no latency.
    log.mag.push_back({.t_s = t, .t_received_s = t, .field_b_gauss = row3(mag, k) / 100.0});
    const double* q = &quat[4 * k];  // w, x, y, z
    const Eigen::Quaterniond q_enu_b(q[0], q[1], q[2], q[3]);
    const Vec<3> p_enu = row3(pos, k);
    log.truth.push_back(
        {.t_s = t,
         .p_n = p_enu.allFinite() ? Vec<3>{p_enu.y(), p_enu.x(), -p_enu.z()} : nan3,
         .v_n = nan3,
         .q_nb = q_enu_b.coeffs().allFinite() ? q_ned_enu * q_enu_b : Eigen::Quaterniond(NAN, NAN, NAN, NAN),
         .omega_b = nan3,
         .specific_force_b = nan3,
         .wind_n = nan3,
         .battery_soc = NAN});
  }
  return trial;
}

}  // namespace

BroadTrial read_broad_trial(const fs::path& file) {
  const QuietHdf5Errors quiet;
  std::string current;  // the dataset being read
  try {
    return read_trial(file, current);
  } catch (const std::bad_alloc&) {
    throw FormatError(file.string() + (current.empty() ? "" : ": dataset " + current) + ": out of memory");
  } catch (const std::length_error&) {
    throw FormatError(file.string() + (current.empty() ? "" : ": dataset " + current) + ": out of memory");
  }
}

std::vector<fs::path> list_broad_trials(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw FormatError(dir.string() + ": not a directory");
  std::vector<fs::path> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".hdf5") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace uavkf::io
