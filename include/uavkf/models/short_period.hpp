#pragma once
// The fixed-wing longitudinal short-period model, shared by the simulator (sim/fixed_wing_short_period.hpp)
// and the estimators (sysid/short_period_identification.hpp). For aerodynamic parameter identification (the
// survey's [18]: Chowdhary & Jategaonkar, "Aerodynamic parameter estimation from flight data
// applying extended and unscented Kalman filter", Aerosp. Sci. Technol. 14(2), 2010).
//
// Perturbations about a trimmed straight and level flight at constant airspeed V (the
// short-period approximation: the speed and the phugoid are slow and left out; Etkin & Reid,
// "Dynamics of Flight", 3rd ed. 1996, ch. 6). α, q, δe are perturbations in rad, rad/s, rad; the
// trim terms (C_L_0, C_m_0) cancel. With q̄ = ½ρV², the lift and moment perturbations
//   ΔC_L = C_Lα α_a + C_Lδe δe,   ΔC_m = C_mα α_a + C_mq (c̄/2V) q + C_mδe δe,
//   α̇ = q − (q̄S/(mV)) ΔC_L = q + a_z/V,   q̇ = (q̄Sc̄/J_y) ΔC_m,                        (1)
//   a_z = −(q̄S/m) ΔC_L (body z, down: the normal accelerometer's perturbation),       (2)
// where α_a = α + w_g/V is the aerodynamic angle of attack, w_g the vertical gust (up). The lift
// due to pitch rate (C_Lq q c̄/2V; C_Lq = 7.95 for the Aerosonde) is left out, as in the classical
// approximation (≈ 5% of C_Lα α_a at the short-period frequency).
//
// In still air α_a = α. An α vane measures α_a (it aligns with the local flow), and so do the
// forces: written in α_a, eq. (1) is the still-air system driven by α̇_a − α̇ = ẇ_g/V, which is
// how an estimator that knows nothing of the gust sees the turbulence (process noise on α_a).
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

#include "uavkf/core/types.hpp"

namespace uavkf {

/// What an estimator is given: mass, geometry and flight condition, SI. The defaults are the
/// Aerosonde of aerosonde_short_period().
struct ShortPeriodGeometry {
  double mass_kg = 13.5;              ///< m
  double wing_area_m2 = 0.55;         ///< S
  double chord_m = 0.18994;           ///< c̄, mean aerodynamic chord
  double inertia_yy_kgm2 = 1.135;     ///< J_y, pitch moment of inertia
  double airspeed_mps = 25.0;         ///< V, trim, held constant
  double air_density_kgpm3 = 1.2682;  ///< ρ
};

/// The non-dimensional stability and control derivatives of eq. (1), per rad; C_m_q is per rad
/// of the non-dimensional pitch rate q c̄/(2V). Templated on the scalar so that one model serves
/// the simulator (double) and the estimators (dual numbers for their Jacobians).
template <class T>
struct BasicShortPeriodDerivatives {
  T C_L_alpha;    ///< lift-curve slope
  T C_L_delta_e;  ///< lift due to elevator
  T C_m_alpha;    ///< static stability (< 0: stable)
  T C_m_q;        ///< pitch damping (< 0: damped)
  T C_m_delta_e;  ///< elevator control power (< 0: trailing edge down pitches the nose down)
};
using ShortPeriodDerivatives = BasicShortPeriodDerivatives<double>;

struct ShortPeriodAircraft {
  ShortPeriodGeometry geometry;
  /// Beard & McLain, "Small Unmanned Aircraft: Theory and Practice" (2012), Appendix E, Aerosonde.
  ShortPeriodDerivatives derivatives{5.61, 0.13, -2.74, -38.21, -0.99};
};

/// The Aerosonde UAV (Beard & McLain 2012, Appendix E): m = 13.5 kg, S = 0.55 m², c̄ = 0.18994 m,
/// J_y = 1.135 kg m², ρ = 1.2682 kg/m³, at V = 25 m/s; C_Lα = 5.61, C_Lδe = 0.13, C_mα = −2.74,
/// C_mq = −38.21, C_mδe = −0.99. Short period ω_n = 10.9 rad/s, ζ = 0.41.
inline ShortPeriodAircraft aerosonde_short_period() { return {}; }

/// Throws std::invalid_argument naming the first field that is not > 0, prefixed by `context`.
inline void require_positive_geometry(const ShortPeriodGeometry& g, const std::string& context) {
  const std::pair<const char*, double> fields[] = {
      {"mass_kg", g.mass_kg},           {"wing_area_m2", g.wing_area_m2},
      {"chord_m", g.chord_m},           {"inertia_yy_kgm2", g.inertia_yy_kgm2},
      {"airspeed_mps", g.airspeed_mps}, {"air_density_kgpm3", g.air_density_kgpm3}};
  for (const auto& [name, value] : fields)
    if (!(value > 0.0) || !std::isfinite(value))
      throw std::invalid_argument(context + ": " + name + " must be finite and > 0 (got " +
                                  std::to_string(value) + ")");
}

inline double dynamic_pressure_pa(const ShortPeriodGeometry& g) {
  return 0.5 * g.air_density_kgpm3 * g.airspeed_mps * g.airspeed_mps;
}

/// Eq. (2): a_z = −(q̄S/m)(C_Lα α_a + C_Lδe δe), m/s².
template <class T>
T short_period_normal_acceleration_mps2(const ShortPeriodGeometry& g, const BasicShortPeriodDerivatives<T>& d,
                                        const T& alpha_aero_rad, double delta_e_rad) {
  const double lift_per_coefficient_mps2 = dynamic_pressure_pa(g) * g.wing_area_m2 / g.mass_kg;
  return -lift_per_coefficient_mps2 * (d.C_L_alpha * alpha_aero_rad + d.C_L_delta_e * delta_e_rad);
}

/// The short-period state: (α, q), or (α_a, q) for a model that leaves the gust out.
template <class T>
struct BasicShortPeriodState {
  T alpha_rad;
  T q_radps;
};
template <class T>
struct BasicShortPeriodRates {
  T alpha_dot_radps;
  T q_dot_radps2;
};

/// Eq. (1): (α̇, q̇) at x with α_a = x.alpha_rad + gust_angle_rad (w_g/V; 0 for a state that is
/// α_a itself). Scalar code: the filters evaluate it at every step and sigma point.
template <class T>
BasicShortPeriodRates<T> short_period_rates(const ShortPeriodGeometry& g,
                                            const BasicShortPeriodDerivatives<T>& d,
                                            const BasicShortPeriodState<T>& x, double delta_e_rad,
                                            double gust_angle_rad) {
  const T alpha_aero = x.alpha_rad + gust_angle_rad;
  const double V = g.airspeed_mps;
  const double moment_per_coefficient =
      dynamic_pressure_pa(g) * g.wing_area_m2 * g.chord_m / g.inertia_yy_kgm2;
  const T a_z = short_period_normal_acceleration_mps2(g, d, alpha_aero, delta_e_rad);
  return {x.q_radps + a_z / V,
          moment_per_coefficient * (d.C_m_alpha * alpha_aero + d.C_m_q * (g.chord_m / (2.0 * V)) * x.q_radps +
                                    d.C_m_delta_e * delta_e_rad)};
}

/// One classical Runge–Kutta (RK4) step of eq. (1) over dt_s with δe held (zero-order) and the
/// gust angle w_g/V linear from its value at the start of the step to that at the end (the
/// Dryden w_g is continuous; its samples are joined linearly). Both 0 for a state that is α_a.
template <class T>
BasicShortPeriodState<T> short_period_rk4_step(const ShortPeriodGeometry& g,
                                               const BasicShortPeriodDerivatives<T>& d,
                                               const BasicShortPeriodState<T>& x, double delta_e_rad,
                                               double dt_s, double gust_angle_start_rad = 0.0,
                                               double gust_angle_end_rad = 0.0) {
  const double gust_angle_mid_rad = 0.5 * (gust_angle_start_rad + gust_angle_end_rad);
  // x + h k, the state at which the next stage is evaluated
  const auto stage = [&](const BasicShortPeriodRates<T>& k, double h, double gust_angle_rad) {
    const BasicShortPeriodState<T> xi{x.alpha_rad + h * k.alpha_dot_radps, x.q_radps + h * k.q_dot_radps2};
    return short_period_rates(g, d, xi, delta_e_rad, gust_angle_rad);
  };
  const BasicShortPeriodRates<T> k1 = short_period_rates(g, d, x, delta_e_rad, gust_angle_start_rad);
  const BasicShortPeriodRates<T> k2 = stage(k1, 0.5 * dt_s, gust_angle_mid_rad);
  const BasicShortPeriodRates<T> k3 = stage(k2, 0.5 * dt_s, gust_angle_mid_rad);
  const BasicShortPeriodRates<T> k4 = stage(k3, dt_s, gust_angle_end_rad);
  const double w = dt_s / 6.0;
  return {
      x.alpha_rad +
          w * (k1.alpha_dot_radps + 2.0 * k2.alpha_dot_radps + 2.0 * k3.alpha_dot_radps + k4.alpha_dot_radps),
      x.q_radps + w * (k1.q_dot_radps2 + 2.0 * k2.q_dot_radps2 + 2.0 * k3.q_dot_radps2 + k4.q_dot_radps2)};
}

/// Eq. (1) in still air as ẋ = A x + B δe, x = (α, q): the dimensional derivatives
/// A = [−Z_α 1; M_α M_q], B = (−Z_δe, M_δe), Z = q̄S C_L/(mV), M = q̄Sc̄ C_m/J_y.
struct ShortPeriodStateSpace {
  Mat<2, 2> A;
  Vec<2> B;  ///< per rad of δe
};
inline ShortPeriodStateSpace short_period_state_space(const ShortPeriodAircraft& aircraft) {
  const ShortPeriodGeometry& g = aircraft.geometry;
  const ShortPeriodDerivatives& d = aircraft.derivatives;
  const double qS = dynamic_pressure_pa(g) * g.wing_area_m2;
  const double Z = qS / (g.mass_kg * g.airspeed_mps);   // per unit C_L, 1/s
  const double M = qS * g.chord_m / g.inertia_yy_kgm2;  // per unit C_m, 1/s²
  ShortPeriodStateSpace ss;
  ss.A << -Z * d.C_L_alpha, 1.0,  //
      M * d.C_m_alpha, M * d.C_m_q * g.chord_m / (2.0 * g.airspeed_mps);
  ss.B << -Z * d.C_L_delta_e, M * d.C_m_delta_e;
  return ss;
}

/// The short-period mode from the derivatives (Etkin & Reid 1996, ch. 6):
/// ω_n² = −M_α − Z_α M_q,  2ζω_n = Z_α − M_q (the characteristic polynomial of A).
struct ShortPeriodMode {
  double natural_frequency_radps = 0.0;
  double damping_ratio = 0.0;
};
inline ShortPeriodMode short_period_mode(const ShortPeriodAircraft& aircraft) {
  const Mat<2, 2> A = short_period_state_space(aircraft).A;
  const double Z_alpha = -A(0, 0), M_alpha = A(1, 0), M_q = A(1, 1);
  const double omega_n = std::sqrt(-M_alpha - Z_alpha * M_q);
  return {omega_n, (Z_alpha - M_q) / (2.0 * omega_n)};
}

/// 1σ white noise on each measured sample; 0 turns a sensor's noise off.
struct ShortPeriodSensorNoise {
  double alpha_sigma_rad = 0.2 * std::numbers::pi / 180.0;  ///< α vane, 0.2°
  double q_sigma_radps = 0.5 * std::numbers::pi / 180.0;    ///< pitch gyro, 0.5°/s
  double a_z_sigma_mps2 = 0.05;                             ///< normal accelerometer
};

/// One sample as recorded: the elevator and the three sensors.
struct ShortPeriodMeasurement {
  double t_s = 0.0;
  double delta_e_rad = 0.0;  ///< held until the next sample
  double alpha_rad = 0.0;    ///< vane: α_a with noise
  double q_radps = 0.0;      ///< gyro
  double a_z_mps2 = 0.0;     ///< eq. (2) with noise
};

}  // namespace uavkf
