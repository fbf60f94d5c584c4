#pragma once
// Rest detection from the IMU alone (VQF's rest detection, Laidig & Seel 2023, sec. 3.3):
// the low-passed gyro small and the low-passed accelerometer within `accel_mps2` of where
// it was when the still phase began, for `time_s`; a raw gyro sample beyond 5x the
// threshold plus 5σ of the gyro's white noise at this dt ends rest at once (a knock does
// not wait for the filter, noise does not end rest). At rest the gyro reads its bias and
// the velocity is zero: the AHRS and the INS fuse both.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "uavkf/core/types.hpp"

namespace uavkf::nav {

struct RestDetectorParams {
  double gyro_radps = 2.0 * std::numbers::pi / 180.0;
  double accel_mps2 = 0.5;
  double time_s = 1.5;
  double filter_time_constant_s = 0.5;
  double gyro_noise_density = 0.004;  ///< rad/s/√Hz, for the knock threshold
};

class RestDetector {
 public:
  explicit RestDetector(RestDetectorParams p = {}) : p_(p) {}

  /// One sample (rad/s, m/s², s); returns whether the sensor is at rest. A sample with
  /// NaN/Inf or dt <= 0 is ignored (the state stays as it was).
  bool update(const Vec<3>& gyro, const Vec<3>& accel, double dt) {
    if (!gyro.allFinite() || !accel.allFinite() || !(dt > 0.0) || !std::isfinite(dt)) return at_rest_;
    const double a = std::min(1.0, dt / p_.filter_time_constant_s);
    if (!started_) {
      gyro_lp_ = gyro;
      accel_lp_ = accel_start_ = accel;
      started_ = true;
    }
    gyro_lp_ += a * (gyro - gyro_lp_);
    accel_lp_ += a * (accel - accel_lp_);
    const bool steady = gyro_lp_.norm() < p_.gyro_radps &&
                        gyro.norm() < 5.0 * (p_.gyro_radps + p_.gyro_noise_density / std::sqrt(dt)) &&
                        (accel_lp_ - accel_start_).norm() < p_.accel_mps2;
    if (!steady) accel_start_ = accel_lp_;
    rest_for_s_ = steady ? rest_for_s_ + dt : 0.0;
    at_rest_ = rest_for_s_ >= p_.time_s;
    return at_rest_;
  }

  bool at_rest() const { return at_rest_; }

 private:
  RestDetectorParams p_;
  bool started_ = false, at_rest_ = false;
  double rest_for_s_ = 0.0;
  Vec<3> gyro_lp_ = Vec<3>::Zero(), accel_lp_ = Vec<3>::Zero(), accel_start_ = Vec<3>::Zero();
};

}  // namespace uavkf::nav
