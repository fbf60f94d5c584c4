// Battery SOC and Thevenin parameters (sysid/battery_soc.hpp) against the simulator's pack
// (sim/battery.hpp, the truth): the estimator's model is the simulator's to rounding, and on
// a simulated flight with a 30% SOC error at the start, a 10% capacity error and a biased
// current sensor the adaptive UKF finds the SOC and the parameters; its RTS pass brings the SOC
// closer to the truth over the flight.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/sim/battery.hpp"
#include "uavkf/sim/simulator.hpp"
#include "uavkf/sysid/battery_soc.hpp"

namespace uavkf::sysid {
namespace test_battery_soc {

// Noise-free samples of a pack whose current ramps linearly between samples (integrated in
// 100 substeps): the estimator's trapezoid over a step is then exact for the SOC, and with
// the true parameters, a known start and no noise its SOC is the truth to rounding.
TEST(BatterySoc, WithTheTrueParametersTheModelIsTheSimulatorsPack) {
  sim::BatteryParams p = sim::battery_450mm();
  p.initial_soc = 0.8;
  sim::Battery pack(p);
  std::vector<BatterySample> samples;
  for (int k = 0; k <= 600; ++k) {
    const double i = 10.0 + 8.0 * std::sin(0.05 * k) + (k / 50 % 2 ? 6.0 : 0.0);
    if (k > 0)
      for (int j = 1; j <= 100; ++j) {
        const double before = samples.back().current_a;
        pack.step(before + (i - before) * (j - 0.5) / 100.0, 0.001);
      }
    samples.push_back({0.1 * k, 0.0, i});
    pack.step(i, 0.0);  // the held current now i: the voltage it reads
    samples.back().voltage_v = pack.terminal_voltage_v();
  }
  TheveninPrior prior;
  prior.cells = p.cells;
  prior.capacity_ah = {p.capacity_ah, 1e-9};
  prior.ocv = p.ocv;
  prior.soc = 0.8;
  prior.soc_sigma = 1e-9;
  prior.v1_sigma_v = 1e-9;
  prior.r0_ohm = {p.r0_ohm, 1e-9};
  prior.r1_ohm = {p.r1_ohm, 1e-9};
  prior.tau1_s = {p.r1_ohm * p.c1_f, 1e-9};
  prior.current_sigma_a = 0.0;
  const Identification id =
      identify_battery(samples, prior, {.method = BatteryMethod::Ekf, .adaptive_noise = false});
  // Rounding of 600 steps of O(1) quantities: 1e-10 is far above it and far below any model error.
  EXPECT_NEAR(id.parameters[0].estimate, pack.state().soc, 1e-10);
  EXPECT_NEAR(id.parameters[1].estimate, p.r0_ohm, 1e-12);
}

// identify/battery_flight.toml: five minutes with a 0.3 A current-sensor bias, in two rounds of
// 80 s of rapid climbs and descents (2 m -> 12 m -> 2 m, 18 times: the current between about
// 1 and 70 A), each followed by a 70 s, 315 m transit at 2 m (about 24 A). The climbs give R0,
// the 70-80 s rounds (two to three τ1) R1 and τ1. Physics at 500 Hz (the battery monitor
// samples at 10 Hz; the vehicle's fastest mode, the 33 ms motor, is well resolved).
sim::SimulationConfig battery_flight(std::uint64_t seed) {
  std::vector<Vec<3>> points;
  for (const double x : {0.0, 315.0}) {  // the start, then the end of the transit out
    points.push_back(Vec<3>(x, 0, -2));
    for (int i = 0; i < 18; ++i) {
      points.push_back(Vec<3>(x, 0, -12));
      points.push_back(Vec<3>(x, 0, -2));
    }
  }
  points.push_back(Vec<3>(0, 0, -2));  // the transit back
  sim::SimulationConfig c;
  c.trajectory = sim::Waypoints{points, 4.5};
  c.initial.p_n = sim::reference_at(c.trajectory, 0.0).p_n;  // on the reference, as a scenario starts
  c.battery.initial_soc = 0.9;
  c.battery.monitor.current_bias_a = 0.3;
  c.duration_s = 300.0;
  c.physics_rate_hz = 500.0;
  c.seed = seed;
  return c;
}

// The flights of seeds 1-3, simulated once for every test that flies them.
const std::vector<FlightLog>& battery_flights() {
  static const std::vector<FlightLog> logs = [] {
    std::vector<FlightLog> out;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) out.push_back(sim::simulate(battery_flight(seed)));
    return out;
  }();
  return logs;
}

TheveninPrior wrong_prior(const sim::BatteryParams& truth) {
  TheveninPrior p;
  p.cells = truth.cells;
  p.capacity_ah = {truth.capacity_ah / 0.9, 0.15};  // the pack has lost 10% of its rated capacity
  p.ocv = truth.ocv;
  p.soc = truth.initial_soc - 0.3;
  p.soc_sigma = 0.3;
  p.v1_sigma_v = 0.01;      // the log starts at takeoff, the pack rested: V1 ≈ 0 (R1 I_idle, mV)
  p.voltage_sigma_v = 0.1;  // the datasheet says 0.1 V; the monitor does 0.02 V
  return p;
}

double soc_at(const FlightLog& log, double t) {
  for (const TruthSample& s : log.truth)
    if (s.t_s >= t) return s.battery_soc;
  return log.truth.back().battery_soc;
}

double soc_error_at(const Identification& id, const FlightLog& log, double t) {
  for (const ConvergenceSample& h : id.history)
    if (h.t_s >= t) return h.estimate[0] - soc_at(log, h.t_s);
  return std::numeric_limits<double>::quiet_NaN();
}

// The RMS of the history's SOC against the truth, over the whole flight.
double soc_rmse(const Identification& id, const FlightLog& log) {
  double sum = 0.0;
  for (const ConvergenceSample& h : id.history) sum += std::pow(h.estimate[0] - soc_at(log, h.t_s), 2);
  return std::sqrt(sum / static_cast<double>(id.history.size()));
}

// Three flights; per method the SOC error 60 s after a 30% error at the start (the survey's
// [20] target: ≤ 2%) and each parameter's error and its ratio to σ. Measured (seeds 1–3):
// coulomb counting keeps the 30% error (−29% at 60 s); the adaptive UKF is +0.0…+1.0% at 60 s,
// the final SOC −1.3…+0.3 points, R0 −0.0…+0.2%, capacity −0.5…+1.1% (the 10% loss found), R1
// −2.6…−5.8% and C1 −1.8…−6.9%, each within 2.9σ. The 5% target on R1 and C1 is met on seed 1
// only: over 60 flights (seeds 1–60) 43 had every parameter within 5% and 3σ, R1 −3.2% ± 2.3%
// (−1.0% ± 2.4% on the same flights with a zero current bias: the unmodelled 0.3 A is −2.2% of
// it), C1 −1.6% ± 2.9%, the worst R1 −9.4% and C1 −7.2%. The bounds below are the three seeds'
// spread with a margin: SOC 2 points, R0 1%, capacity 2.5%, R1 8%, C1 9%; each within 3σ.
TEST(BatterySoc, AdaptiveUkfFindsSocAndParametersOnAFlight) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const sim::SimulationConfig c = battery_flight(seed);
    const FlightLog& log = battery_flights()[seed - 1];
    ASSERT_FALSE(log.battery.empty());
    const TheveninPrior prior = wrong_prior(c.battery);
    const double truth[] = {log.truth.back().battery_soc, c.battery.r0_ohm, c.battery.r1_ohm, c.battery.c1_f,
                            c.battery.capacity_ah};
    const Identification coulomb =
        identify_battery(log.battery, prior, {.method = BatteryMethod::CoulombCounting});
    EXPECT_GT(std::abs(soc_error_at(coulomb, log, 60.0)), 0.25);  // nothing corrects the start
    const Identification id = identify_battery(log.battery, prior, {.method = BatteryMethod::Ukf});
    ASSERT_EQ(id.method, "adaptive_ukf");
    EXPECT_LE(std::abs(soc_error_at(id, log, 60.0)), 0.02) << "seed " << seed;
    for (std::size_t i = 0; i < id.parameters.size(); ++i) {
      const IdentifiedParameter& p = id.parameters[i];
      const double e = p.estimate / truth[i] - 1.0, z = (p.estimate - truth[i]) / p.sigma;
      std::printf("seed %d %s %s %.5g ± %.2g (%+.1f%%, %.1fσ)\n", static_cast<int>(seed), id.method.c_str(),
                  p.name.c_str(), p.estimate, p.sigma, 100.0 * e, z);
      const double tolerance = p.name == "SOC"        ? 0.02 / truth[i]
                               : p.name == "R0"       ? 0.01
                               : p.name == "capacity" ? 0.025
                               : p.name == "R1"       ? 0.08
                                                      : 0.09;
      EXPECT_LT(std::abs(e), tolerance) << p.name << ", seed " << seed;
      EXPECT_LT(std::abs(z), 3.0) << p.name << ", seed " << seed;
    }
  }
}

// The RTS pass on the same flights: given the whole flight, the SOC is closer to the truth than
// the forward filter's. Measured (seeds 1–3): SOC RMSE over the flight forward 1.11, 1.22, 1.18%,
// smoothed 0.15, 0.33, 0.26%; at 60 s forward +0.97, +0.28, +0.002%, smoothed +0.15, −0.11,
// +0.12%. At 60 s the forward error of seed 3 happens to cross zero, so that figure is compared
// by its largest over the three flights; the RMSE on each.
TEST(BatterySoc, SmoothedSocIsCloserToTheTruthThanTheFilters) {
  double worst_forward_60 = 0.0, worst_smoothed_60 = 0.0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const sim::SimulationConfig c = battery_flight(seed);
    const FlightLog& log = battery_flights()[seed - 1];
    const TheveninPrior prior = wrong_prior(c.battery);
    const Identification forward = identify_battery(log.battery, prior, {.method = BatteryMethod::Ukf});
    const Identification smoothed =
        identify_battery(log.battery, prior, {.method = BatteryMethod::Ukf, .smooth = true});
    const double e_f = soc_error_at(forward, log, 60.0), e_s = soc_error_at(smoothed, log, 60.0);
    const double rmse_f = soc_rmse(forward, log), rmse_s = soc_rmse(smoothed, log);
    std::printf("seed %d SOC error at 60 s %+.3f%% -> %+.3f%% smoothed; RMSE %.2f%% -> %.2f%%\n",
                static_cast<int>(seed), 100.0 * e_f, 100.0 * e_s, 100.0 * rmse_f, 100.0 * rmse_s);
    worst_forward_60 = std::max(worst_forward_60, std::abs(e_f));
    worst_smoothed_60 = std::max(worst_smoothed_60, std::abs(e_s));
    EXPECT_LT(rmse_s, 0.5 * rmse_f) << "seed " << seed;
    // The backward pass starts from the last filtered belief: the last row and the parameters
    // are the forward filter's to the bit. Before it, smoothing never widens the SOC's σ or a
    // log-parameter's (σ/estimate, the delta method's; 1e-9: rounding).
    ASSERT_EQ(smoothed.history.size(), forward.history.size());
    EXPECT_EQ(smoothed.history.back().estimate, forward.history.back().estimate);
    EXPECT_EQ(smoothed.history.back().sigma, forward.history.back().sigma);
    for (std::size_t i = 0; i < forward.parameters.size(); ++i)
      EXPECT_EQ(smoothed.parameters[i].estimate, forward.parameters[i].estimate);
    for (std::size_t k = 0; k < forward.history.size(); ++k) {
      const ConvergenceSample &f = forward.history[k], &h = smoothed.history[k];
      EXPECT_EQ(h.t_s, f.t_s);
      EXPECT_LE(h.sigma[0], f.sigma[0] * (1.0 + 1e-9)) << "SOC, row " << k << ", seed " << seed;
      for (std::size_t i = 1; i < f.sigma.size(); ++i)
        EXPECT_LE(h.sigma[i] / h.estimate[i], f.sigma[i] / f.estimate[i] * (1.0 + 1e-9))
            << "parameter " << i << ", row " << k << ", seed " << seed;
    }
  }
  EXPECT_LT(worst_smoothed_60, 0.5 * worst_forward_60);
  const TheveninPrior prior = wrong_prior(sim::battery_450mm());
  EXPECT_THROW(identify_battery(battery_flights()[0].battery, prior,
                                {.method = BatteryMethod::CoulombCounting, .smooth = true}),
               std::invalid_argument);
}

TEST(BatterySoc, BadSamplesAreSkippedAndAnEmptyRecordIsRefused) {
  const TheveninPrior prior = wrong_prior(sim::battery_450mm());
  EXPECT_THROW(identify_battery({}, prior, {}), std::invalid_argument);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<BatterySample> s{{0.0, 15.5, 10.0},
                                     {0.1, nan, 10.0},
                                     {0.1, 15.4, 10.0},
                                     {0.05, 15.4, 10.0},
                                     {0.2, 15.4, std::numeric_limits<double>::infinity()}};
  std::size_t skipped = 0;
  const Identification id = identify_battery(s, prior, {}, &skipped);
  EXPECT_EQ(skipped, 3u);  // NaN voltage, time going back, infinite current
  EXPECT_TRUE(std::isfinite(id.parameters[0].estimate));
  // The smoothed pass skips the same samples and ends on the same belief.
  std::size_t skipped_smoothed = 0;
  const Identification smoothed = identify_battery(s, prior, {.smooth = true}, &skipped_smoothed);
  EXPECT_EQ(skipped_smoothed, 3u);
  EXPECT_EQ(smoothed.parameters[0].estimate, id.parameters[0].estimate);
  TheveninPrior bad = prior;
  bad.r0_ohm.median = -1.0;
  EXPECT_THROW(
      {
        try {
          identify_battery(s, bad, {});
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("r0_ohm"), std::string::npos) << e.what();
          throw;
        }
      },
      std::invalid_argument);
}

}  // namespace test_battery_soc
}  // namespace uavkf::sysid
