#pragma once
// A downward optical-flow sensor (PX4Flow-like) in PX4 EKF2's convention: over each interval
// the sensor integrates the apparent rotation of the ground image,
//   flow = ∫ (ω_xy + los) dt + n,   los = [v_y, −v_x]_b / d,
// d the distance along z_b to the ground, v_b the body-frame velocity over ground, and its
// own gyro ∫ ω dt, so that flow − gyro_xy is the line-of-sight rate an estimator fuses
// (PX4 EKF2 optflow fusion; Honegger et al., "An open source and open hardware embedded
// metric optical flow CMOS camera", ICRA 2013). Outside [min, max] distance the image has no
// usable texture: quality 0 and flow = the gyro part (plus the flow noise) only.
#include <cstdint>
#include <random>

#include <Eigen/Geometry>

#include "uavkf/core/types.hpp"
#include "uavkf/data/flight_log.hpp"

namespace uavkf::sim {

struct OpticalFlowParams {
  bool enabled = true;
  double rate_hz = 20.0;
  double latency_s = 0.0;
  double flow_noise_radps = 0.05;  ///< σ of the mean flow rate over an interval
  double min_distance_m = 0.3;
  double max_distance_m = 20.0;
  double ground_z_n_m = 0.0;
};

class OpticalFlowSensor {
 public:
  OpticalFlowSensor(OpticalFlowParams p, std::uint64_t seed) : p_(p), rng_(seed) {}
  const OpticalFlowParams& params() const { return p_; }

  /// Integrates one physics step of length dt.
  void integrate(double dt_s, const Vec<3>& p_n, const Vec<3>& v_n, const Eigen::Quaterniond& q_nb,
                 const Vec<3>& omega_b);
  /// The sample over the steps integrated since the last one; restarts the integration.
  FlowSample measure(double t_s);

 private:
  OpticalFlowParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  Vec<2> flow_ = Vec<2>::Zero();
  Vec<3> gyro_ = Vec<3>::Zero();
  double dt_ = 0.0;
  double textured_dt_ = 0.0;  ///< the part of the interval with the ground in view
};

}  // namespace uavkf::sim
