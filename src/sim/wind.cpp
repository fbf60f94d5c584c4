#include "uavkf/sim/wind.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace uavkf::sim {

namespace {

constexpr double kMetresPerFoot = 0.3048;
constexpr double kLowAltitudeCeilingM = 1000.0 * kMetresPerFoot;

// The v/w shaping filter σ√T (1 + √3 T s)/(1 + T s)² = σ√T (√3/(1 + T s) + (1 − √3)/(1 + T s)²)
// as two lags in cascade with unit-variance states,
//   ż₁ = −z₁/T + √(2/T) n,  ż₂ = (z₁ − z₂)/T,  output σ (√3 z₁ + (1 − √3) z₂)/√2,
// stationary covariance P∞ = [1 ½; ½ ½]. Exact discretisation over β = dt/T (Van Loan 1978,
// IEEE TAC 23(3)):
//   Φ = e^{−β} [1 0; β 1],  Q_d = ∫₀ˣ e^{−u} [1 u/2; u/2 u²/4] du,  x = 2β,
// i.e. Q_d = [P(1,x)  P(2,x)/2; P(2,x)/2  P(3,x)/2], P the regularised lower incomplete gamma
// function. That equals P∞ − Φ P∞ Φᵀ (so P∞ is kept exactly) without its cancellation as
// β → 0, where the entries shrink as β, β², β³.
//
// P(2, x) and P(3, x): 1 − e^{−x} Σ_{n<a} xⁿ/n!, or for x < 1, where that cancels, the
// series e^{−x} Σ_{n≥a} xⁿ/n!.
std::pair<double, double> gamma_p_2_3(double x) {
  const double e = std::exp(-x);
  // `!(x < 1)`: a NaN takes the closed form too (the series' stopping test never holds for it).
  if (!(x < 1.0)) return {1.0 - e * (1.0 + x), 1.0 - e * (1.0 + x + 0.5 * x * x)};
  double tail3 = 0.0, term = x * x * x / 6.0;
  for (int n = 4; tail3 + term != tail3; ++n) {
    tail3 += term;
    term *= x / n;
  }
  return {e * (0.5 * x * x + tail3), e * tail3};
}

template <class Draw>
void advance_lateral(Vec<2>& z, double beta, Draw& draw) {
  const double n1 = draw(), n2 = draw();  // sequenced: the same seed gives the same stream
  const double x = 2.0 * beta;
  const auto [p2, p3] = gamma_p_2_3(x);
  const double q11 = -std::expm1(-x), q12 = 0.5 * p2, q22 = 0.5 * p3;
  const double l11 = std::sqrt(q11);  // Cholesky factor of Q_d
  const double l21 = q12 / l11;
  const double l22 = std::sqrt(std::max(q22 - l21 * l21, 0.0));
  const double decay = std::exp(-beta);
  z = Vec<2>{decay * z(0) + l11 * n1, decay * (beta * z(0) + z(1)) + l21 * n1 + l22 * n2};
}

double lateral_output(const Vec<2>& z) {
  constexpr double s3 = std::numbers::sqrt3;
  return (s3 * z(0) + (1.0 - s3) * z(1)) / std::numbers::sqrt2;
}

Vec3 gust_velocity(const Gust& g, double t_s) {
  const double tau = t_s - g.start_s;
  if (tau < 0.0 || tau > g.duration_s) return Vec3::Zero();
  return 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * tau / g.duration_s)) * g.amplitude_n_mps;
}

}  // namespace

DrydenScales dryden_scales(const DrydenTurbulence& p, double altitude_m) {
  const double h_ft = std::min(std::max(altitude_m, p.min_altitude_m), kLowAltitudeCeilingM) / kMetresPerFoot;
  const double k = 0.177 + 0.000823 * h_ft;
  const double sigma_w = 0.1 * p.wind_speed_20ft_mps;  // a ratio: any unit of W20
  const double sigma_uv = sigma_w / std::pow(k, 0.4);
  const double length_uv_m = h_ft / std::pow(k, 1.2) * kMetresPerFoot;
  return {Vec3{sigma_uv, sigma_uv, sigma_w}, Vec3{length_uv_m, length_uv_m, h_ft * kMetresPerFoot}};
}

WindField::WindField(WindParams params, std::uint64_t seed) : params_(std::move(params)), rng_(seed) {
  const DrydenTurbulence& d = params_.turbulence;
  if (!(d.wind_speed_20ft_mps >= 0.0) || !(d.min_altitude_m > 0.0) || !(d.min_airspeed_mps > 0.0))
    throw std::invalid_argument("wind: W20 must be >= 0, the altitude and airspeed floors > 0");
  for (const Gust& g : params_.gusts)
    if (!(g.duration_s > 0.0)) throw std::invalid_argument("wind: gust duration must be > 0");
  const Vec3& m = params_.mean_n_mps;
  const double horizontal = std::hypot(m.x(), m.y());
  const double c = horizontal > 0.0 ? m.x() / horizontal : 1.0;
  const double s = horizontal > 0.0 ? m.y() / horizontal : 0.0;
  R_nt_ << c, -s, 0.0,  //
      s, c, 0.0,        //
      0.0, 0.0, 1.0;
  // Stationary start: z ~ N(0, P∞), chol(P∞) = [1 0; ½ ½].
  u_ = normal_(rng_);
  for (Vec<2>* z : {&v_, &w_}) {
    const double n1 = normal_(rng_), n2 = normal_(rng_);
    *z = Vec<2>{n1, 0.5 * (n1 + n2)};
  }
}

Vec3 WindField::step(double t_s, double dt_s, double altitude_m, double airspeed_mps) {
  if (!(dt_s > 0.0)) throw std::invalid_argument("wind: dt must be > 0");
  const DrydenScales k = dryden_scales(params_.turbulence, altitude_m);
  const double speed = std::max(airspeed_mps, params_.turbulence.min_airspeed_mps);
  const Vec3 beta = (dt_s * speed) * k.length_m.cwiseInverse();  // dt/T, T = L/V
  // u: first-order Gauss–Markov, exact: z ← e^{−β} z + √(1 − e^{−2β}) n.
  auto draw = [this] { return normal_(rng_); };
  u_ = std::exp(-beta(0)) * u_ + std::sqrt(-std::expm1(-2.0 * beta(0))) * draw();
  advance_lateral(v_, beta(1), draw);
  advance_lateral(w_, beta(2), draw);
  const Vec3 turbulence_t = k.sigma_mps.cwiseProduct(Vec3{u_, lateral_output(v_), lateral_output(w_)});
  Vec3 wind_n = params_.mean_n_mps + R_nt_ * turbulence_t;
  for (const Gust& g : params_.gusts) wind_n += gust_velocity(g, t_s);
  return wind_n;
}

}  // namespace uavkf::sim
