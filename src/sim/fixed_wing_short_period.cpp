#include "uavkf/sim/fixed_wing_short_period.hpp"

#include <cmath>
#include <random>
#include <span>
#include <stdexcept>
#include <string>

namespace uavkf::sim {

namespace {

void require(bool ok, const char* field, const char* condition, double value) {
  if (!ok)
    throw std::invalid_argument(std::string("short-period flight: ") + field + " must be " + condition +
                                " (got " + std::to_string(value) + ")");
}

void validate(const ShortPeriodFlightParams& p) {
  require_positive_geometry(p.aircraft.geometry, "short-period flight: aircraft.geometry");
  require(std::isfinite(p.duration_s) && p.duration_s > 0.0, "duration_s", "finite and > 0", p.duration_s);
  require(p.sample_rate_hz > 0.0, "sample_rate_hz", "> 0", p.sample_rate_hz);
  require(p.physics_rate_hz > 0.0, "physics_rate_hz", "> 0", p.physics_rate_hz);
  const double substeps = p.physics_rate_hz / p.sample_rate_hz;
  require(std::abs(substeps - std::round(substeps)) < 1e-9 && std::round(substeps) >= 1.0, "physics_rate_hz",
          "a multiple of sample_rate_hz", p.physics_rate_hz);
  require(std::isfinite(p.altitude_m), "altitude_m", "finite", p.altitude_m);
  const auto non_negative = [](double x) { return x >= 0.0 && std::isfinite(x); };
  require(non_negative(p.noise.alpha_sigma_rad), "noise.alpha_sigma_rad", "finite and >= 0",
          p.noise.alpha_sigma_rad);
  require(non_negative(p.noise.q_sigma_radps), "noise.q_sigma_radps", "finite and >= 0",
          p.noise.q_sigma_radps);
  require(non_negative(p.noise.a_z_sigma_mps2), "noise.a_z_sigma_mps2", "finite and >= 0",
          p.noise.a_z_sigma_mps2);
  for (const ElevatorManoeuvre& m : p.manoeuvres) {
    require(m.input == ElevatorInput::Step || (m.pulse_width_s > 0.0 && std::isfinite(m.pulse_width_s)),
            "manoeuvres[].pulse_width_s", "finite and > 0", m.pulse_width_s);
    require(std::isfinite(m.start_s), "manoeuvres[].start_s", "finite", m.start_s);
    require(std::isfinite(m.amplitude_rad), "manoeuvres[].amplitude_rad", "finite", m.amplitude_rad);
  }
}

// +1 / −1 / 0 of a manoeuvre's pulse train at τ = t − start.
double manoeuvre_shape(const ElevatorManoeuvre& m, double tau_s) {
  if (tau_s < 0.0) return 0.0;
  if (m.input == ElevatorInput::Step) return 1.0;
  static constexpr double kDoublet[] = {1.0, 1.0};  // widths in Δ
  static constexpr double kThreeTwoOneOne[] = {3.0, 2.0, 1.0, 1.0};
  const std::span<const double> widths = m.input == ElevatorInput::Doublet
                                             ? std::span<const double>(kDoublet)
                                             : std::span<const double>(kThreeTwoOneOne);
  double sign = 1.0, end_s = 0.0;
  for (const double w : widths) {
    end_s += w * m.pulse_width_s;
    if (tau_s < end_s) return sign;
    sign = -sign;
  }
  return 0.0;
}

}  // namespace

double elevator_deflection_rad(std::span<const ElevatorManoeuvre> manoeuvres, double t_s) {
  double delta_e_rad = 0.0;
  for (const ElevatorManoeuvre& m : manoeuvres)
    delta_e_rad += m.amplitude_rad * manoeuvre_shape(m, t_s - m.start_s);
  return delta_e_rad;
}

ShortPeriodFlight simulate_short_period(const ShortPeriodFlightParams& p) {
  validate(p);
  const ShortPeriodGeometry& g = p.aircraft.geometry;
  const ShortPeriodDerivatives& d = p.aircraft.derivatives;
  const double V = g.airspeed_mps;
  const auto n = static_cast<std::size_t>(std::llround(p.duration_s * p.sample_rate_hz));
  const int substeps = static_cast<int>(std::lround(p.physics_rate_hz / p.sample_rate_hz));
  const double dt_sample_s = 1.0 / p.sample_rate_hz;
  const double dt_physics_s = dt_sample_s / substeps;

  std::mt19937_64 rng(p.seed);
  std::normal_distribution<double> n01;
  // The turbulence from its own stream, so that turning it on or off leaves the sensor noise.
  WindField wind(WindParams{.turbulence = p.turbulence}, p.seed ^ 0x9e3779b97f4a7c15ULL);
  const bool turbulent = p.turbulence.wind_speed_20ft_mps > 0.0;
  // w_g (up) = −(NED down wind), at the physics steps' boundaries.
  auto next_gust_mps = [&](double t_s) {
    return turbulent ? -wind.step(t_s, dt_physics_s, p.altitude_m, V).z() : 0.0;
  };

  ShortPeriodFlight flight;
  flight.measured.reserve(n);
  flight.truth.reserve(n);
  double gust_mps = next_gust_mps(0.0);
  // Trimmed in the local air mass at t = 0: α_a = 0.
  BasicShortPeriodState<double> x{-gust_mps / V, 0.0};
  for (std::size_t k = 0; k < n; ++k) {
    const double t_s = static_cast<double>(k) * dt_sample_s;
    const double delta_e_rad = elevator_deflection_rad(p.manoeuvres, t_s);
    const double alpha_aero_rad = x.alpha_rad + gust_mps / V;
    flight.truth.push_back({t_s, x.alpha_rad, alpha_aero_rad, x.q_radps, gust_mps});
    flight.measured.push_back({t_s, delta_e_rad, alpha_aero_rad + p.noise.alpha_sigma_rad * n01(rng),
                               x.q_radps + p.noise.q_sigma_radps * n01(rng),
                               short_period_normal_acceleration_mps2(g, d, alpha_aero_rad, delta_e_rad) +
                                   p.noise.a_z_sigma_mps2 * n01(rng)});
    for (int i = 0; i < substeps; ++i) {
      const double gust_next_mps = next_gust_mps(t_s + (i + 1) * dt_physics_s);
      x = short_period_rk4_step(g, d, x, delta_e_rad, dt_physics_s, gust_mps / V, gust_next_mps / V);
      gust_mps = gust_next_mps;
    }
  }
  return flight;
}

}  // namespace uavkf::sim
