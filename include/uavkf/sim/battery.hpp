#pragma once
// LiPo pack as a Thevenin equivalent circuit (series R0, one R1‖C1 pair, OCV source) driven by
// the motor current, and the battery monitor that measures it. The standard model of the
// SOC-estimation literature: Plett, "Battery Management Systems, Vol. I: Battery Modeling",
// Artech House 2015, ch. 2 (with one RC pair); Chen & Rincón-Mora, "Accurate electrical battery
// model capable of predicting runtime and I–V performance", IEEE Trans. Energy Convers. 21(2),
// 504–511, 2006 (two pairs; we keep the short one).
//
// Discharge current I > 0, pack quantities (n cells in series: n·OCV, R and C of the pack):
//   (1) SOĊ = −I / (3600 Q)                      Q in Ah
//   (2) V̇1  = −V1 / (R1 C1) + I / C1
//   (3) V   = n·OCV(SOC) − I R0 − V1
// Over a step Δt with I held constant (zero-order hold) both are integrated exactly
// (Plett ch. 2's discrete-time model, with V1 = R1 i_R1):
//   (4) SOC⁺ = SOC − I Δt / (3600 Q),   V1⁺ = a V1 + (1 − a) R1 I,   a = exp(−Δt / (R1 C1)).
// SOC is clamped to [0, 1]. At empty it stays 0 and OCV stays at its 0% table value while the
// current keeps flowing: the model has no cut-off (the simulator keeps flying on an empty or
// saturated pack; the log's SOC and voltage show it).
//
// The load: electrical power P = Σ k_Q ωᵢ³ / η + V I_av (shaft power of the rotors through the
// propulsion efficiency, plus the avionics), and I = P / V. With E = n·OCV − V1 − R0 I_av and
// the motor current I_m = I − I_av, V I_m = P_m = Σ k_Q ωᵢ³ / η gives
//   (5) R0 I_m² − E I_m + P_m = 0,   I_m = 2 P_m / (E + √(E² − 4 R0 P_m)),
// the root on the high-voltage branch (V > E/2), written without the cancellation of
// (E − √·)/(2 R0). Past the pack's maximum power E²/(4 R0) there is no root: the load is
// saturated at the maximum-power current I_m = E / (2 R0) and flagged. The current is solved
// at the state at the start of a step and held over it (eq. 4).
#include <cstdint>
#include <random>
#include <vector>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/data/ocv_table.hpp"
#include "uavkf/sim/quadrotor.hpp"

namespace uavkf::sim {

/// Chen & Rincón-Mora's (2006) V_OC(SOC) fit to a TCL PL-383562 850 mAh polymer Li-ion (LiPo)
/// cell charged to 4.1 V: OCV = −1.031 e^(−35 SOC) + 3.685 + 0.2156 SOC − 0.1178 SOC²
/// + 0.3201 SOC³, tabulated at 22 points (0.1 mV rounding; the interpolant is within 7 mV of
/// the fit, within 2 mV above 20% SOC). 2.654 V at 0%, 4.103 V at 100%.
OcvTable lipo_ocv_chen_rincon_mora_2006();

/// The pack's voltage and current sensor (a power module), each sample with white noise.
struct BatteryMonitorParams {
  double rate_hz = 10.0;
  double voltage_sigma_v = 0.02;  ///< 1σ per sample
  double current_sigma_a = 0.1;   ///< 1σ per sample
  double current_bias_a = 0.0;    ///< constant offset of the current sensor (a zero error), A
};

/// Pack parameters, SI units; the defaults are the 450 mm preset.
struct BatteryParams {
  int cells = 4;                                    ///< in series
  double capacity_ah = 5.0;                         ///< Q
  double r0_ohm = 0.016;                            ///< series resistance, pack
  double r1_ohm = 0.010;                            ///< RC-pair resistance, pack
  double c1_f = 3300.0;                             ///< RC-pair capacitance, pack (τ1 = R1 C1)
  double initial_soc = 1.0;                         ///< [0, 1]
  OcvTable ocv = lipo_ocv_chen_rincon_mora_2006();  ///< per cell
  double avionics_current_a = 0.3;                  ///< non-motor load, A
  double propulsion_efficiency = 0.8;               ///< η = shaft / electrical power, (0, 1]
  BatteryMonitorParams monitor;
};

/// A 4S 5000 mAh LiPo for the 1.5 kg quadrotor_450mm(): representative values (battery.cpp).
BatteryParams battery_450mm();

/// The Crazyflie 2.1's stock 1S 250 mAh LiPo (Bitcraze), for crazyflie_2_1() (battery.cpp).
BatteryParams battery_crazyflie_2_1();

/// Mechanical power the rotors absorb, W: Σ eᵢ k_Q |ωᵢ|³ (aerodynamic torque k_Q ω², scaled by
/// the rotor's effectiveness as in QuadrotorDynamics::wrench, times ω; rotor inertia neglected
/// as there).
double shaft_power_w(const QuadrotorParams& vehicle, const QuadrotorState& x);

/// The whole battery state (truth).
struct BatteryState {
  double soc = 1.0;        ///< state of charge, [0, 1]
  double v1_v = 0.0;       ///< RC-pair (polarisation) voltage, V
  double current_a = 0.0;  ///< current held over the last step, A (discharge > 0)
};

/// What the pack delivers for a demanded shaft power.
struct BatteryLoad {
  double current_a;  ///< total, motors and avionics
  bool saturated;    ///< demand above the maximum power; current_a is the maximum-power current
};

class Battery {
 public:
  /// Throws std::invalid_argument naming the field for out-of-range parameters.
  explicit Battery(BatteryParams params);

  const BatteryParams& params() const { return params_; }
  const BatteryState& state() const { return state_; }
  /// Throws std::invalid_argument for an SOC outside [0, 1].
  void set_state(const BatteryState& s);

  double open_circuit_voltage_v() const;  ///< n·OCV(SOC)
  double terminal_voltage_v() const;      ///< eq. 3 with the held current

  /// The current for a rotor shaft power, from eq. 5 at the present state.
  BatteryLoad load_for_shaft_power(double shaft_power_w) const;

  /// Advances by dt_s ≥ 0 with current_a held (eq. 4) and stores it as the present current.
  void step(double current_a, double dt_s);

 private:
  BatteryParams params_;
  BatteryState state_;
};

class BatteryMonitor {
 public:
  /// Throws std::invalid_argument for a rate ≤ 0 or a negative σ.
  BatteryMonitor(BatteryMonitorParams p, std::uint64_t seed);
  const BatteryMonitorParams& params() const { return p_; }
  /// Terminal voltage and current of `battery` now, each plus its noise.
  BatterySample measure(double t_s, const Battery& battery);

 private:
  BatteryMonitorParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

}  // namespace uavkf::sim
