#pragma once
// UWB two-way ranging to fixed anchors (indoor flight; the survey's ref. [12]): one range per
// sample, the anchors in turn (a tag ranges to one anchor at a time),
//   r = |p − a_i| + n + b_nlos,   b_nlos ~ Exp(mean nlos_bias_mean_m) with nlos_probability,
// the positive bias of a blocked line of sight that makes UWB errors heavy-tailed.
#include <cstdint>
#include <random>
#include <vector>

#include "uavkf/core/types.hpp"
#include "uavkf/data/flight_log.hpp"

namespace uavkf::sim {

struct UwbParams {
  bool enabled = false;   ///< indoor: off unless anchors are given
  double rate_hz = 20.0;  ///< ranges per second, all anchors together
  double latency_s = 0.0;
  double noise_sigma_m = 0.1;  ///< DW1000 class line-of-sight accuracy
  double nlos_probability = 0.0;
  double nlos_bias_mean_m = 0.5;
  std::vector<UwbAnchor> anchors;
};

class UwbRadio {
 public:
  UwbRadio(UwbParams p, std::uint64_t seed);
  const UwbParams& params() const { return p_; }
  UwbSample measure(double t_s, const Vec<3>& p_n);

 private:
  UwbParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::exponential_distribution<double> nlos_;
  std::size_t next_ = 0;
};

}  // namespace uavkf::sim
