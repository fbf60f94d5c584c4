// The battery model against closed forms: coulomb counting, the RC step response and its exact
// discretisation, the OCV table, the power balance that sets the motor current, and the
// monitor's noise.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/sim/battery.hpp"

namespace uavkf::sim {
namespace test_battery {

TEST(Battery, OcvIsExactAtBreakpointsLinearBetweenAndMonotone) {
  const OcvTable t = lipo_ocv_chen_rincon_mora_2006();
  for (std::size_t i = 0; i < t.soc.size(); ++i) EXPECT_EQ(cell_ocv_v(t, t.soc[i]), t.cell_v[i]);
  // Midpoints: a + ½(b − a) against (a + b)/2, equal up to one rounding each (≤ 1e-15 V at 4 V).
  for (std::size_t i = 0; i + 1 < t.soc.size(); ++i)
    EXPECT_NEAR(cell_ocv_v(t, 0.5 * (t.soc[i] + t.soc[i + 1])), 0.5 * (t.cell_v[i] + t.cell_v[i + 1]), 1e-15);
  double previous = cell_ocv_v(t, 0.0);
  for (int k = 1; k <= 10000; ++k) {
    const double v = cell_ocv_v(t, k / 10000.0);
    EXPECT_GT(v, previous);
    previous = v;
  }
  EXPECT_EQ(cell_ocv_v(t, -0.1), t.cell_v.front());  // clamped
  EXPECT_EQ(cell_ocv_v(t, 1.1), t.cell_v.back());
  // The breakpoints are Chen & Rincón-Mora's fit rounded to 0.1 mV.
  for (std::size_t i = 0; i < t.soc.size(); ++i) {
    const double z = t.soc[i];
    const double fit =
        -1.031 * std::exp(-35.0 * z) + 3.685 + 0.2156 * z - 0.1178 * z * z + 0.3201 * z * z * z;
    EXPECT_NEAR(t.cell_v[i], fit, 0.5e-4 + 1e-12) << "SOC " << z;
  }
}

TEST(Battery, TerminalVoltageAtRestIsCellsTimesOcv) {
  for (const BatteryParams& p : {battery_450mm(), battery_crazyflie_2_1()}) {
    Battery b(p);
    EXPECT_EQ(b.terminal_voltage_v(), p.cells * p.ocv.cell_v.back());  // full, no load
    for (double soc : {0.0, 0.05, 0.37, 0.5, 0.93}) {
      b.set_state({soc, 0.0, 0.0});
      EXPECT_EQ(b.terminal_voltage_v(), p.cells * cell_ocv_v(p.ocv, soc));
    }
  }
}

// SOC drop = I T / (3600 Q). 3000 steps, each subtracting ~1e-4 from a number ≤ 1 and rounding
// by ≤ 1.1e-16: ≤ 3.3e-13 in the worst case, so 1e-12 holds with margin.
TEST(Battery, ConstantCurrentDrainsChargeByCoulombCounting) {
  const BatteryParams p = battery_450mm();
  const double current = 20.0, duration = 300.0, dt = 0.1;
  Battery b(p);
  for (int k = 0; k < 3000; ++k) b.step(current, dt);
  const double expected = current * duration / (3600.0 * p.capacity_ah);  // 1/3
  std::printf("SOC drop %.15f, I T / (3600 Q) %.15f\n", 1.0 - b.state().soc, expected);
  EXPECT_NEAR(1.0 - b.state().soc, expected, 1e-12);
  Battery once(p);
  once.step(current, duration);
  EXPECT_NEAR(1.0 - once.state().soc, expected, 1e-15);
}

// V1(t) = I R1 (1 − e^(−t/τ1)) from V1 = 0. The discretisation is exact, so every step size
// reaches the same V1 up to round-off: ≤ 10⁴ steps of one multiply-add each, ≤ 2.2e-12 of
// I R1 in the worst case; 1e-11 of I R1 (2e-12 V here) is the tolerance.
TEST(Battery, RcPairFollowsTheStepResponseForAnyStepSize) {
  const BatteryParams p = battery_450mm();
  const double current = 20.0, tau = p.r1_ohm * p.c1_f, v_inf = current * p.r1_ohm;
  double worst = 0.0;
  for (double t : {10.0, 33.0, 100.0}) {
    const double expected = v_inf * -std::expm1(-t / tau);
    for (double dt : {0.01, 0.1, 1.0, t}) {
      Battery b(p);
      const int n = static_cast<int>(std::lround(t / dt));
      for (int k = 0; k < n; ++k) b.step(current, dt);
      worst = std::max(worst, std::abs(b.state().v1_v - expected));
      EXPECT_NEAR(b.state().v1_v, expected, 1e-11 * v_inf) << "t " << t << " dt " << dt;
      // Eq. 3 under load: the terminal voltage sags by I R0 + V1.
      EXPECT_NEAR(b.terminal_voltage_v(), b.open_circuit_voltage_v() - current * p.r0_ohm - b.state().v1_v,
                  1e-12);
    }
  }
  std::printf("V1 worst error over t and dt: %.3g V (I R1 = %.3g V)\n", worst, v_inf);
  // Relaxation: with the load removed V1 decays as e^(−t/τ1).
  Battery b(p);
  b.set_state({0.8, v_inf, 0.0});
  for (int k = 0; k < 330; ++k) b.step(0.0, 0.1);
  EXPECT_NEAR(b.state().v1_v, v_inf * std::exp(-1.0), 1e-11 * v_inf);
}

// E = n·OCV − V1 − R0 I_av, P_m = Σ k_Q ω³ / η; the textbook root of R0 I_m² − E I_m + P_m = 0.
double closed_form_current(const Battery& b, double shaft_w) {
  const BatteryParams& p = b.params();
  const double e = b.open_circuit_voltage_v() - b.state().v1_v - p.r0_ohm * p.avionics_current_a;
  const double p_m = shaft_w / p.propulsion_efficiency;
  return p.avionics_current_a + (e - std::sqrt(e * e - 4.0 * p.r0_ohm * p_m)) / (2.0 * p.r0_ohm);
}

QuadrotorState hovering(const QuadrotorParams& vehicle) {
  QuadrotorState x;
  x.rotor_speed_radps = Vec4::Constant(QuadrotorDynamics(vehicle).hover_rotor_speed());
  return x;
}

// Plausible range for the 1.5 kg quadrotor on 4S 5000 mAh: such vehicles fly 8–16 min on the
// usable 80% of the pack, i.e. 4 Ah / (8–16 min) = 15–30 A. (The vehicle's k_Q puts the shaft
// power at 281 W, so the electrical power is ~350 W rather than the 150–250 W typical of this
// class: a figure of merit ≈ 0.3 against momentum theory's ~80 W ideal for 10" rotors.)
TEST(Battery, HoverCurrentSolvesThePowerBalance) {
  const QuadrotorParams vehicle = quadrotor_450mm();
  const QuadrotorState x = hovering(vehicle);
  const double w = x.rotor_speed_radps(0);
  const double shaft = shaft_power_w(vehicle, x);
  EXPECT_NEAR(shaft, 4.0 * vehicle.torque_coefficient * w * w * w, 1e-12 * shaft);
  for (double soc : {1.0, 0.5, 0.1}) {
    Battery b(battery_450mm());
    b.set_state({soc, 0.05, 0.0});  // some polarisation from the flight so far
    const BatteryLoad load = b.load_for_shaft_power(shaft);
    ASSERT_FALSE(load.saturated);
    // The two root formulas differ by the cancellation in E − √(…): ~1e-14 relative.
    EXPECT_NEAR(load.current_a, closed_form_current(b, shaft), 1e-12 * load.current_a);
    const BatteryParams& p = b.params();
    const double v = b.open_circuit_voltage_v() - b.state().v1_v - p.r0_ohm * load.current_a;
    const double demanded = shaft / p.propulsion_efficiency + v * p.avionics_current_a;
    EXPECT_NEAR(v * load.current_a, demanded, 1e-9 * demanded);  // P = V(I) I
    std::printf("450 mm hover at SOC %.1f: shaft %.1f W, %.2f A at %.2f V (%.0f W)\n", soc, shaft,
                load.current_a, v, v * load.current_a);
    EXPECT_GT(load.current_a, 15.0);
    EXPECT_LT(load.current_a, 30.0);
  }
  // The Crazyflie: Bitcraze measured ≈ 2 A near hover, the 2.1 thrust stand's power map
  // ≈ 1.7 A at 3.7 V; the model, on the stand's coefficients, 1.40 A (battery.cpp). The range
  // brackets them within 25%: 1.2–2.5 A.
  const QuadrotorParams cf = crazyflie_2_1();
  const Battery b(battery_crazyflie_2_1());
  const BatteryLoad load = b.load_for_shaft_power(shaft_power_w(cf, hovering(cf)));
  std::printf("Crazyflie hover: shaft %.2f W, %.2f A\n", shaft_power_w(cf, hovering(cf)), load.current_a);
  EXPECT_FALSE(load.saturated);
  EXPECT_GT(load.current_a, 1.2);
  EXPECT_LT(load.current_a, 2.5);
}

TEST(Battery, DemandAboveTheMaximumPowerSaturatesAtTheMaximumPowerPoint) {
  Battery b(battery_crazyflie_2_1());
  const BatteryParams& p = b.params();
  const double e = b.open_circuit_voltage_v() - p.r0_ohm * p.avionics_current_a;
  const double p_max = e * e / (4.0 * p.r0_ohm);  // W, at V = E/2
  EXPECT_FALSE(b.load_for_shaft_power(0.99 * p_max * p.propulsion_efficiency).saturated);
  const BatteryLoad load = b.load_for_shaft_power(1.01 * p_max * p.propulsion_efficiency);
  EXPECT_TRUE(load.saturated);
  const double i_m = load.current_a - p.avionics_current_a;
  EXPECT_NEAR(i_m, e / (2.0 * p.r0_ohm), 1e-12 * i_m);
  EXPECT_NEAR((e - p.r0_ohm * i_m) * i_m, p_max, 1e-12 * p_max);
  b.set_state({0.5, 10.0, 0.0});  // E < 0 (absurd polarisation): nothing for the motors
  const BatteryLoad dead = b.load_for_shaft_power(1.0);
  EXPECT_TRUE(dead.saturated);
  EXPECT_EQ(dead.current_a, p.avionics_current_a);
}

TEST(Battery, AnEmptyPackStaysEmptyAtTheZeroPercentVoltage) {
  Battery b(battery_crazyflie_2_1());
  b.set_state({0.01, 0.0, 0.0});
  for (int k = 0; k < 100; ++k) b.step(3.0, 1.0);  // 3 A for 100 s: 83 mAh from 2.5 mAh left
  EXPECT_EQ(b.state().soc, 0.0);
  EXPECT_EQ(b.open_circuit_voltage_v(), b.params().cells * b.params().ocv.cell_v.front());
  b.step(0.0, 1.0);
  EXPECT_EQ(b.state().soc, 0.0);
}

TEST(Battery, OutOfRangeParametersAndStatesThrow) {
  BatteryParams p = battery_450mm();
  p.r0_ohm = 0.0;
  EXPECT_THROW(Battery{p}, std::invalid_argument);
  p = battery_450mm();
  p.propulsion_efficiency = 1.2;
  EXPECT_THROW(Battery{p}, std::invalid_argument);
  p = battery_450mm();
  p.ocv.cell_v[3] = p.ocv.cell_v[2];  // not strictly increasing
  EXPECT_THROW(Battery{p}, std::invalid_argument);
  Battery b(battery_450mm());
  EXPECT_THROW(b.set_state({1.5, 0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(BatteryMonitor({0.0, 0.01, 0.01}, 1), std::invalid_argument);
}

struct Moments {
  double mean_v = 0.0, std_v = 0.0, mean_i = 0.0, std_i = 0.0;
};

Moments sample_moments(const std::vector<BatterySample>& s, double v_true, double i_true) {
  Moments m;
  for (const BatterySample& x : s) {
    m.mean_v += x.voltage_v - v_true;
    m.mean_i += x.current_a - i_true;
    m.std_v += (x.voltage_v - v_true) * (x.voltage_v - v_true);
    m.std_i += (x.current_a - i_true) * (x.current_a - i_true);
  }
  const double n = static_cast<double>(s.size());
  m.mean_v /= n, m.mean_i /= n;
  m.std_v = std::sqrt(m.std_v / n), m.std_i = std::sqrt(m.std_i / n);
  return m;
}

// 10⁴ samples: a sample σ scatters by 1/√(2N) = 0.7%, so 10% is a 14σ margin; the means by
// σ/√N = 1% of σ, checked at 5%.
TEST(Battery, MonitorNoiseHasTheConfiguredSigmaAndIsSeeded) {
  const BatteryParams p = battery_450mm();
  Battery b(p);
  b.step(22.0, 0.01);
  auto record = [&](std::uint64_t seed) {
    BatteryMonitor m(p.monitor, seed);
    std::vector<BatterySample> s;
    for (int k = 0; k < 10000; ++k) s.push_back(m.measure(k / p.monitor.rate_hz, b));
    return s;
  };
  const std::vector<BatterySample> s = record(7);
  const Moments m = sample_moments(s, b.terminal_voltage_v(), 22.0);
  std::printf("monitor: σ_V %.4g (%.4g), σ_I %.4g (%.4g)\n", m.std_v, p.monitor.voltage_sigma_v, m.std_i,
              p.monitor.current_sigma_a);
  EXPECT_NEAR(m.std_v / p.monitor.voltage_sigma_v, 1.0, 0.1);
  EXPECT_NEAR(m.std_i / p.monitor.current_sigma_a, 1.0, 0.1);
  EXPECT_LT(std::abs(m.mean_v), 0.05 * p.monitor.voltage_sigma_v);
  EXPECT_LT(std::abs(m.mean_i), 0.05 * p.monitor.current_sigma_a);
  EXPECT_EQ(s[10].t_s, 1.0);
  const std::vector<BatterySample> same = record(7), other = record(8);
  for (std::size_t k = 0; k < s.size(); ++k) {
    ASSERT_EQ(s[k].voltage_v, same[k].voltage_v);
    ASSERT_EQ(s[k].current_a, same[k].current_a);
  }
  EXPECT_NE(s[0].voltage_v, other[0].voltage_v);
}

}  // namespace test_battery
}  // namespace uavkf::sim
