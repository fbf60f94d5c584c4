#include "uavkf/sim/uwb.hpp"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace uavkf::sim {

UwbRadio::UwbRadio(UwbParams p, std::uint64_t seed)
    : p_(std::move(p)), rng_(seed), nlos_(1.0 / std::max(p_.nlos_bias_mean_m, 1e-9)) {
  if (p_.enabled && p_.anchors.empty()) throw std::invalid_argument("UWB: enabled without anchors");
}

UwbSample UwbRadio::measure(double t_s, const Vec<3>& p_n) {
  const UwbAnchor& a = p_.anchors[next_];
  next_ = (next_ + 1) % p_.anchors.size();
  double r = (p_n - a.p_n).norm() + p_.noise_sigma_m * normal_(rng_);
  const bool blocked = uniform_(rng_) < p_.nlos_probability;
  const double bias = nlos_(rng_);
  if (blocked) r += bias;
  return {t_s, t_s + p_.latency_s, a.id, r};
}

}  // namespace uavkf::sim
