// Rotor loss of effectiveness estimated from the IMU and the rotor speeds
// (fdi/rotor_effectiveness.hpp), on simulated hovers: the target is a 30% loss isolated
// within 1 s. Tolerances: the accelerometer's turn-on bias (σ 0.04 g) moves every estimate by
// about b/g together, up to ~0.08 at 2σ, hence 0.1 on an absolute estimate and the isolation
// on the deficit against the other rotors, which that bias does not move.
#include <cmath>

#include "scenario/simulated_quadrotor.hpp"
#include "test_support.hpp"
#include "uavkf/fdi/rotor_effectiveness.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::fdi {
namespace test_rotor_effectiveness {

constexpr double kFaultS = 4.0;

// One flight for every check (each simulated flight costs ~2 s under the sanitizers): a hover
// whose rotor 2 loses 30% of its effectiveness at 4 s, healthy before.
sim::SimulationConfig hover_losing_rotor_2() {
  sim::SimulationConfig c;
  c.trajectory = sim::Hover{Vec<3>(0.0, 0.0, -5.0)};
  c.initial.p_n = Vec<3>(0.0, 0.0, -5.0);
  c.duration_s = 7.0;
  c.seed = 3;
  c.actuator_faults.push_back({.rotor = 2, .start_s = kFaultS, .effectiveness = 0.7});
  return c;
}

const RotorEffectivenessSample& at(const std::vector<RotorEffectivenessSample>& history, double t) {
  return *std::lower_bound(history.begin(), history.end(), t,
                           [](const RotorEffectivenessSample& s, double v) { return s.t_s < v; });
}

TEST(RotorEffectiveness,
     GivenA30PercentLossInHoverWhenEstimatedThenTheRotorIsIsolatedWithinASecondAndNotBefore) {
  // GIVEN a hover in which rotor 2 loses 30% of its effectiveness at 4 s
  const sim::SimulationConfig c = hover_losing_rotor_2();
  const FlightLog log = sim::simulate(c);
  for (const RotorEffectivenessMethod method :
       {RotorEffectivenessMethod::TwoStage, RotorEffectivenessMethod::AdaptiveAugmented}) {
    const char* name =
        method == RotorEffectivenessMethod::TwoStage ? "two-stage KF" : "adaptive augmented KF";
    SCOPED_TRACE(name);
    // WHEN each estimator estimates the rotors' effectiveness and the isolation judges it
    std::size_t skipped = 99;
    const std::vector<RotorEffectivenessSample> history =
        estimate_rotor_effectiveness(log, scenario::rotor_craft(c.vehicle),
                                     scenario::rotor_effectiveness_noise(c.imu), method, 0.0, &skipped);
    const std::vector<RotorFaultAlarm> alarms = isolate_rotor_faults(history);
    EXPECT_EQ(skipped, 0u);
    // THEN while healthy the effectiveness is 1 within the common-mode tolerance, no alarm
    const RotorEffectivenessSample& healthy = at(history, kFaultS - 0.1);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(healthy.effectiveness(i), 1.0, 0.1) << "rotor " << i;
    // AND the first alarm is rotor 2's, within 1 s of the fault
    ASSERT_FALSE(alarms.empty());
    const RotorFaultAlarm& first = alarms.front();
    EXPECT_EQ(first.rotor, 2);
    EXPECT_GE(first.t_s, kFaultS);
    EXPECT_LT(first.t_s - kFaultS, 1.0);
    EXPECT_EQ(alarms.size(), 1u);
    std::printf("%s: 30%% loss of rotor 2 isolated after %.3f s (deficit %.3f)\n", name, first.t_s - kFaultS,
                first.deficit);
    // AND two seconds on, the estimate is the truth within the common-mode tolerance, and the
    // deficit against the other rotors (free of it) within 0.03
    const RotorEffectivenessSample& s = at(history, kFaultS + 2.0);
    EXPECT_NEAR(s.effectiveness(2), 0.7, 0.1);
    for (int i : {0, 1, 3}) EXPECT_NEAR(s.effectiveness(i), 1.0, 0.1) << "rotor " << i;
    const double others = (s.effectiveness.sum() - s.effectiveness(2)) / 3.0;
    EXPECT_NEAR(others - s.effectiveness(2), 0.3, 0.03);
  }
}

TEST(RotorEffectivenessEstimator, GivenANonFiniteSampleWhenSteppedThenItIsRefusedAndTheEstimateKept) {
  const sim::SimulationConfig c = hover_losing_rotor_2();
  for (const RotorEffectivenessMethod method :
       {RotorEffectivenessMethod::TwoStage, RotorEffectivenessMethod::AdaptiveAugmented}) {
    // GIVEN an estimator 50 samples into a hover whose rotor 2 has lost 30% (so the estimate
    // has moved from its prior)
    RotorEffectivenessEstimator e(scenario::rotor_craft(c.vehicle),
                                  scenario::rotor_effectiveness_noise(c.imu), method);
    const Vec<4> w(650.0, 650.0, 650.0 / std::sqrt(0.7), 650.0);  // the speeds that hold the hover then
    const double g = 4.0 * c.vehicle.thrust_coefficient * 650.0 * 650.0 / c.vehicle.mass_kg;
    ImuSample s{0.0, 0.004, Vec<3>::Zero(), Vec<3>(0.0, 0.0, -g), Vec<3>::Zero(), Vec<3>::Zero()};
    for (int k = 1; k <= 50; ++k) {
      s.t_s = 0.004 * k;
      ASSERT_EQ(e.step(s, w, w), Status::Accepted);
    }
    const Vec<4> gamma = e.effectiveness();
    const Mat<4, 4> P = e.covariance();
    const double nis = e.nis(), fading = e.fading_factor();
    EXPECT_LT(gamma(2), 0.8);  // it has learned the loss
    // WHEN a NaN gyro sample, NaN rotor speeds and a zero interval arrive
    ImuSample bad = s;
    bad.gyro_radps.x() = NAN;
    ImuSample zero_dt = s;
    zero_dt.dt_s = 0.0;
    // THEN each is refused and the estimate, its covariance, NIS and fading are unchanged
    EXPECT_EQ(e.step(bad, w, w), Status::InvalidInput);
    EXPECT_EQ(e.step(s, Vec<4>::Constant(NAN), w), Status::InvalidInput);
    EXPECT_EQ(e.step(zero_dt, w, w), Status::InvalidInput);
    EXPECT_EQ(e.effectiveness(), gamma);
    EXPECT_EQ(e.covariance(), P);
    EXPECT_EQ(e.nis(), nis);
    EXPECT_EQ(e.fading_factor(), fading);
  }
}

}  // namespace test_rotor_effectiveness
}  // namespace uavkf::fdi
