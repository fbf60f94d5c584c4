#pragma once
// Rotor coefficients from a thrust-stand sweep (data/thrust_stand.hpp), by recursive least
// squares (sysid/recursive_least_squares.hpp) over the rows:
//   thrust  T = k_T Σᵢ ωᵢ² + T₀          (T₀: the load cell's zero; one k_T for the rotors)
//   power   P = k_P Σᵢ ωᵢ³ + P₀          (k_P = k_Q / η: the stand measures electrical power, not
//                                          torque, so k_Q comes with the drive's efficiency η)
//   speed   ω̄ = a · pwm + ω₀             (rotor mean, over the rows where the rotors spin)
// Each σ is the least-squares one, the posterior covariance scaled by the residual variance
// σ̂² = RSS/(n − p). The rows of a sweep are not independent (a slow ramp, correlated model
// error), so σ says how well the rows pin the model, not how much another sweep may differ.
// One k_T, not one per rotor: the stand measures the rotors' total thrust while all four follow
// one command, so their speeds move together and a per-rotor fit is collinear; on the
// Crazyflie sweep it gives coefficients from −1.8e-7 to 2.5e-7 (negative ones) with σ that
// ignore the model error it fits. Per-rotor coefficients need a stand that loads one rotor.
#include <cmath>
#include <limits>
#include <span>
#include <utility>
#include <vector>

#include "uavkf/data/thrust_stand.hpp"
#include "uavkf/sysid/recursive_least_squares.hpp"

namespace uavkf::sysid {

struct ParameterEstimate {
  double estimate = 0.0;
  double sigma = 0.0;
};

struct ThrustStandFit {
  ParameterEstimate k_thrust;            ///< N/(rad/s)², of each rotor
  ParameterEstimate thrust_offset_n;     ///< T₀
  ParameterEstimate k_power;             ///< W/(rad/s)³ = k_Q/η
  ParameterEstimate power_offset_w;      ///< P₀
  ParameterEstimate speed_per_pwm;       ///< (rad/s) per PWM count
  ParameterEstimate speed_offset_radps;  ///< ω₀
  double thrust_residual_rms_n = 0.0;    ///< of the thrust fit
  std::size_t samples = 0, spinning_samples = 0;
};

/// The coefficients in print order, named as in `uavkf identify --thrust-stand --json`.
inline std::vector<std::pair<const char*, ParameterEstimate>> named_parameters(const ThrustStandFit& f) {
  return {{"k_T", f.k_thrust},  // one for the rotors
          {"thrust_offset_N", f.thrust_offset_n},
          {"k_Q_over_efficiency", f.k_power},
          {"power_offset_W", f.power_offset_w},
          {"rotor_speed_per_pwm", f.speed_per_pwm},
          {"rotor_speed_offset_radps", f.speed_offset_radps}};
}

/// The least-squares fit of y = φᵀθ over n rows (row(k) gives φ and y; false skips a row),
/// with θ scaled by `scale` inside (θ = scale ∘ θ̃, θ̃ of order one) so that the diffuse prior
/// (σ = 1e4 in θ̃) is negligible and the update well conditioned.
template <int P, class Row>
Gaussian<Vec<P>> least_squares(std::size_t n, const Vec<P>& scale, Row&& row, double* residual_rms = nullptr,
                               std::size_t* used = nullptr) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  RecursiveLeastSquares<P> rls(Gaussian<Vec<P>>{Vec<P>::Zero(), Mat<P, P>::Identity() * 1e8});
  std::size_t m = 0;
  Vec<P> phi;
  double y = 0.0;
  // A row that is skipped, or that the filter refuses, counts in neither pass.
  std::vector<bool> fused(n, false);
  for (std::size_t k = 0; k < n; ++k) {
    if (!row(k, phi, y)) continue;
    fused[k] = rls.add(Vec<P>(phi.cwiseProduct(scale)), y, 1.0).status == Status::Accepted;
    m += fused[k];
  }
  double rss = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!fused[k]) continue;
    static_cast<void>(row(k, phi, y));
    const double e = y - phi.cwiseProduct(scale).dot(rls.estimate());
    rss += e * e;
  }
  const double variance = m > static_cast<std::size_t>(P) ? rss / static_cast<double>(m - P) : kNaN;
  if (residual_rms) *residual_rms = m ? std::sqrt(rss / static_cast<double>(m)) : kNaN;
  if (used) *used = m;
  const Mat<P, P> D = scale.asDiagonal();
  return {D * rls.estimate(), D * rls.belief().cov * D * variance};
}

/// A sweep that rises to its highest command and falls back, cut after its peak: two sweeps of
/// one vehicle. Empty halves when the sweep only rises (its peak is its last row).
inline std::pair<std::span<const ThrustStandSample>, std::span<const ThrustStandSample>> split_at_peak_pwm(
    std::span<const ThrustStandSample> s) {
  std::size_t peak = 0;
  for (std::size_t k = 0; k < s.size(); ++k)
    if (s[k].pwm > s[peak].pwm) peak = k;
  if (peak + 1 >= s.size()) return {};
  return {s.first(peak + 1), s.subspan(peak + 1)};
}

/// The fit of every map; σ is NaN for a map with no more rows than parameters.
inline ThrustStandFit fit_thrust_stand(std::span<const ThrustStandSample> s) {
  ThrustStandFit f;
  f.samples = s.size();
  const auto at = [](const auto& g, int i) { return ParameterEstimate{g.mean(i), std::sqrt(g.cov(i, i))}; };
  const auto thrust = least_squares<2>(
      s.size(), Vec<2>(1e-8, 1e-2),
      [&](std::size_t k, Vec<2>& phi, double& y) {
        phi = Vec<2>(s[k].rotor_speed_radps.squaredNorm(), 1.0);
        y = s[k].thrust_n;
        return true;
      },
      &f.thrust_residual_rms_n);
  f.k_thrust = at(thrust, 0);
  f.thrust_offset_n = at(thrust, 1);
  const auto power =
      least_squares<2>(s.size(), Vec<2>(1e-10, 1.0), [&](std::size_t k, Vec<2>& phi, double& y) {
        phi = Vec<2>(s[k].rotor_speed_radps.array().cube().sum(), 1.0);
        y = s[k].power_w;
        return true;
      });
  f.k_power = at(power, 0);
  f.power_offset_w = at(power, 1);
  const auto speed = least_squares<2>(
      s.size(), Vec<2>(0.1, 100.0),
      [&](std::size_t k, Vec<2>& phi, double& y) {
        phi = Vec<2>(s[k].pwm, 1.0);
        y = s[k].rotor_speed_radps.mean();
        return s[k].rotor_speed_radps.minCoeff() > 0.0;  // a stopped rotor is off the line
      },
      nullptr, &f.spinning_samples);
  f.speed_per_pwm = at(speed, 0);
  f.speed_offset_radps = at(speed, 1);
  return f;
}

}  // namespace uavkf::sysid
