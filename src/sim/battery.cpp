#include "uavkf/sim/battery.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace uavkf::sim {

OcvTable lipo_ocv_chen_rincon_mora_2006() {
  // Denser below 15% SOC, where the e^(−35 SOC) term bends the curve.
  return {{0.0,   0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.05, 0.06, 0.08, 0.1,
           0.125, 0.15,  0.2,  0.3,   0.4,  0.5,  0.6,  0.7,  0.8,  0.9,  1.0},
          {2.6540, 2.8206, 2.9606, 3.0783, 3.1773, 3.3306, 3.4392, 3.5164, 3.5713, 3.6390, 3.6746,
           3.6978, 3.7104, 3.7250, 3.7477, 3.7729, 3.8034, 3.8411, 3.8880, 3.9460, 4.0170, 4.1029}};
}

// The defaults, representative of a 4S 5000 mAh 30C-class hobby pack rather than one product:
// R0 = 4 mΩ per cell (a new pack's DC resistance); R1 ≈ 0.6 R0 and τ1 = R1 C1 = 33 s, the ratio
// and time constant of Chen & Rincón-Mora's short RC pair at 50% SOC (R = 0.0467 Ω,
// C ≈ 703 F against R_series = 0.0745 Ω); 0.3 A of avionics (flight controller, GNSS,
// telemetry through a BEC); η = 0.8, a brushless motor and ESC near hover throttle; a power
// module at 10 Hz with 20 mV and 0.1 A noise.
BatteryParams battery_450mm() { return {}; }

BatteryParams battery_crazyflie_2_1() {
  BatteryParams p;
  p.cells = 1;
  p.capacity_ah = 0.25;  // Bitcraze's stock Crazyflie 2.1 battery: 1S LiPo, 250 mAh
  // R0 + R1 = 0.16 Ω, in line with the ≈ 0.18 Ω sag (4.01 V at 0.24 A, 3.67 V at 2.11 A) of
  // Bitcraze's 2015 thrust-stand table (wiki.bitcraze.io, misc:investigations:thrust), which
  // includes the power path; R1/R0 and τ1 = 33 s as for the 450 mm pack.
  p.r0_ohm = 0.10;
  p.r1_ohm = 0.06;
  p.c1_f = 550.0;
  p.avionics_current_a = 0.24;  // the same table at 0% PWM (motors off)
  // η = 1: crazyflie_2_1()'s k_Q is the thrust stand's electrical k_Q/η (quadrotor.hpp), so
  // k_Q ω³ is already the motors' electrical power. At hover that is 4.6 W; the stand's own
  // power map adds an offset of 1.79 W where this model has the avionics' 0.24 A. The model
  // hovers at 1.40 A (tests/sim/test_battery.cpp) against ≈ 2 A in Bitcraze's 2015 table
  // (2.11 A at 3.67 V for 28.6 g); with Förster's 2.0 coefficients it drew 2.9 A.
  p.propulsion_efficiency = 1.0;
  // The stock Crazyflie measures only the battery voltage (ADC); the current channel stands
  // for an add-on power monitor. Representative noise.
  p.monitor = {10.0, 0.01, 0.02};
  return p;
}

double shaft_power_w(const QuadrotorParams& vehicle, const QuadrotorState& x) {
  double p = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double w = std::abs(x.rotor_speed_radps(i));
    p += x.rotor_effectiveness(i) * vehicle.torque_coefficient * w * w * w;
  }
  return p;
}

namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("battery parameters: " + what);
}

bool in_unit_interval(double x) { return x >= 0.0 && x <= 1.0; }

}  // namespace

Battery::Battery(BatteryParams params) : params_(std::move(params)) {
  const BatteryParams& p = params_;
  require(p.cells >= 1, "cells must be >= 1");
  require(p.capacity_ah > 0.0, "capacity_ah must be > 0");
  require(p.r0_ohm > 0.0 && p.r1_ohm > 0.0 && p.c1_f > 0.0, "r0_ohm, r1_ohm, c1_f must be > 0");
  require(in_unit_interval(p.initial_soc), "initial_soc must be in [0, 1]");
  require(p.avionics_current_a >= 0.0, "avionics_current_a must be >= 0");
  require(p.propulsion_efficiency > 0.0 && p.propulsion_efficiency <= 1.0,
          "propulsion_efficiency must be in (0, 1]");
  const OcvTable& t = p.ocv;
  require(t.soc.size() >= 2 && t.soc.size() == t.cell_v.size(),
          "ocv needs >= 2 breakpoints and one voltage per breakpoint");
  require(t.soc.front() == 0.0 && t.soc.back() == 1.0, "ocv.soc must run from 0 to 1");
  for (std::size_t i = 1; i < t.soc.size(); ++i)
    require(t.soc[i] > t.soc[i - 1] && t.cell_v[i] > t.cell_v[i - 1],
            "ocv.soc and ocv.cell_v must be strictly increasing");
  state_.soc = p.initial_soc;
}

void Battery::set_state(const BatteryState& s) {
  if (!in_unit_interval(s.soc)) throw std::invalid_argument("battery state: soc must be in [0, 1]");
  state_ = s;
}

double Battery::open_circuit_voltage_v() const { return params_.cells * cell_ocv_v(params_.ocv, state_.soc); }

double Battery::terminal_voltage_v() const {
  return open_circuit_voltage_v() - state_.current_a * params_.r0_ohm - state_.v1_v;
}

BatteryLoad Battery::load_for_shaft_power(double shaft_power_w) const {
  const double r0 = params_.r0_ohm;
  const double i_av = params_.avionics_current_a;
  const double e = open_circuit_voltage_v() - state_.v1_v - r0 * i_av;
  const double p_m = std::max(shaft_power_w, 0.0) / params_.propulsion_efficiency;
  const double disc = e * e - 4.0 * r0 * p_m;
  if (e <= 0.0 || disc < 0.0) return {i_av + std::max(e, 0.0) / (2.0 * r0), true};
  return {i_av + 2.0 * p_m / (e + std::sqrt(disc)), false};
}

void Battery::step(double current_a, double dt_s) {
  const BatteryParams& p = params_;
  const double x = -dt_s / (p.r1_ohm * p.c1_f);
  const double one_minus_a = -std::expm1(x);  // 1 − a without cancellation for Δt ≪ τ1
  state_.soc = std::clamp(state_.soc - current_a * dt_s / (3600.0 * p.capacity_ah), 0.0, 1.0);
  state_.v1_v = std::exp(x) * state_.v1_v + one_minus_a * p.r1_ohm * current_a;
  state_.current_a = current_a;
}

BatteryMonitor::BatteryMonitor(BatteryMonitorParams p, std::uint64_t seed) : p_(p), rng_(seed) {
  if (!(p_.rate_hz > 0.0) || !(p_.voltage_sigma_v >= 0.0) || !(p_.current_sigma_a >= 0.0) ||
      !std::isfinite(p_.current_bias_a))
    throw std::invalid_argument("battery monitor: rate_hz must be > 0, the sigmas >= 0 and the bias finite");
}

BatterySample BatteryMonitor::measure(double t_s, const Battery& battery) {
  const double v = battery.terminal_voltage_v() + p_.voltage_sigma_v * normal_(rng_);
  const double i = battery.state().current_a + p_.current_bias_a + p_.current_sigma_a * normal_(rng_);
  return {t_s, v, i};
}

}  // namespace uavkf::sim
