// Fixed-wing short-period identification (the survey's [18], Chowdhary & Jategaonkar 2010): the
// simulator (sim/fixed_wing_short_period.hpp) against the closed-form linear system, and the EKF,
// iterated EKF, UKF and output error (sysid/short_period_identification.hpp) on one flight, over
// a Monte Carlo, in MIL-F-8785C light turbulence, without excitation and on bad input; equation
// error by recursive least squares (the survey's [13]) without noise, on the shipped config's
// flight and against the batch least-squares solution.
//
// The flights: the Aerosonde (Beard & McLain 2012) from trim, a 3-2-1-1 (Δ = 0.15 s) at 1 s and
// a doublet (Δ = 0.2 s) at 3.5 s, repeated every 5 s, 0.15 rad (8.6°) each. Δ = 0.15 s puts
// ω_n = 10.9 rad/s inside the 3-2-1-1's half-power band, 0.28/Δ … 2.65/Δ = 1.9 … 18 rad/s; the
// doublet's amplitude spectrum peaks at 2.33/Δ = 11.7 rad/s (both from the pulses' Fourier
// transforms). Sensors: α vane 0.2°, gyro 0.5°/s, a_z 0.05 m/s² (1σ, white). Every estimator
// starts from 70% of each true derivative; the filters' prior is ±50% (1σ) around it.
#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include "uavkf/sim/fixed_wing_short_period.hpp"
#include "uavkf/sysid/short_period_identification.hpp"

namespace uavkf::sysid {
namespace test_short_period {

// MIL-F-8785C's "light" turbulence at low altitude, W20 = 15 kt (sim/wind.hpp).
constexpr double kMilSpecLightW20Mps = 7.7;

sim::ShortPeriodFlightParams identification_flight(double duration_s, double sample_rate_hz, double w20_mps,
                                                   std::uint64_t seed) {
  sim::ShortPeriodFlightParams p;
  p.duration_s = duration_s;
  p.sample_rate_hz = sample_rate_hz;
  p.physics_rate_hz = 200.0;
  p.turbulence.wind_speed_20ft_mps = w20_mps;
  p.seed = seed;
  for (double t0 = 1.0; t0 + 1.05 <= duration_s; t0 += 5.0) {
    p.manoeuvres.push_back({sim::ElevatorInput::ThreeTwoOneOne, t0, 0.15, 0.15});
    if (t0 + 2.9 <= duration_s) p.manoeuvres.push_back({sim::ElevatorInput::Doublet, t0 + 2.5, 0.2, 0.15});
  }
  return p;
}

ShortPeriodDerivatives initial_guess(const ShortPeriodDerivatives& d) {
  return {0.7 * d.C_L_alpha, 0.7 * d.C_L_delta_e, 0.7 * d.C_m_alpha, 0.7 * d.C_m_q, 0.7 * d.C_m_delta_e};
}

// The filters know the sensors' noise and the turbulence's intensity and scale (sim/wind.hpp's
// Dryden scales at the flight's altitude).
ShortPeriodFilterOptions filter_options(const sim::ShortPeriodFlightParams& p, int iterations = 1) {
  const sim::DrydenScales scales = sim::dryden_scales(p.turbulence, p.altitude_m);
  ShortPeriodFilterOptions o;
  o.noise = p.noise;
  o.gust_sigma_mps = scales.sigma_mps.z();
  o.gust_length_m = scales.length_m.z();
  o.iterations = iterations;
  return o;
}

OutputErrorOptions output_error_options(const sim::ShortPeriodFlightParams& p) {
  OutputErrorOptions o;
  o.noise = p.noise;
  return o;
}

EquationErrorOptions equation_error_options(const sim::ShortPeriodFlightParams& p) {
  EquationErrorOptions o;
  o.noise = p.noise;
  return o;
}

// EKF, IEKF (2 linearisations: a third moves no estimate by 0.01%), UKF and output error on one record.
std::vector<Identification> identify_with_every_estimator(const sim::ShortPeriodFlightParams& p,
                                                          const sim::ShortPeriodFlight& flight) {
  const ShortPeriodDerivatives& truth = p.aircraft.derivatives;
  const ShortPeriodDerivatives guess = initial_guess(truth);
  const ShortPeriodPrior prior = relative_prior(guess, 0.5);
  const ShortPeriodGeometry& g = p.aircraft.geometry;
  return {identify_short_period_ekf(flight.measured, g, prior, filter_options(p), truth),
          identify_short_period_ekf(flight.measured, g, prior, filter_options(p, 2), truth),
          identify_short_period_ukf(flight.measured, g, prior, filter_options(p), truth),
          identify_short_period_output_error(flight.measured, g, guess, output_error_options(p), truth)};
}

void print(const Identification& id) {
  std::printf("%-12s %6.3f s:", id.method.c_str(), id.cost_s);
  for (const IdentifiedParameter& q : id.parameters)
    std::printf("  %s %+6.2f%% (σ %5.2f%%, %+5.2fσ)", q.name.c_str(), 100.0 * relative_error(q),
                100.0 * q.sigma / std::abs(*q.truth), normalised_error(q));
  std::printf("\n");
}

// GIVEN still air, no noise and an elevator step of 0.05 rad WHEN simulated THEN the response is
// the linear system's ẋ = A x + B δe, with A and B written out here from eq. (1) (and equal to
// short_period_state_space's): x(τ) = A⁻¹(e^{Aτ} − I) B δe after the step, to 1e-6 at every
// sample (RK4 at 200 Hz errs by ~1e-8 rad here), and 9 s after it the steady state −A⁻¹B δe to 1e-6
// (the transient has decayed by e^{−ζω_n·9 s} ≈ e^{−40}); a_z there is −(q̄S/m)(C_Lα α + C_Lδe δe).
TEST(ShortPeriodSimulator, StepResponseMatchesTheLinearSystemInStillAir) {
  sim::ShortPeriodFlightParams p;
  p.noise = {0.0, 0.0, 0.0};
  p.duration_s = 10.0;
  const double step_rad = 0.05;
  p.manoeuvres = {{sim::ElevatorInput::Step, 1.0, 0.0, step_rad}};
  const sim::ShortPeriodFlight flight = sim::simulate_short_period(p);

  const ShortPeriodGeometry& g = p.aircraft.geometry;
  const ShortPeriodDerivatives& d = p.aircraft.derivatives;
  const double V = g.airspeed_mps;
  const double qS = 0.5 * g.air_density_kgpm3 * V * V * g.wing_area_m2;
  const double Z = qS / (g.mass_kg * V), M = qS * g.chord_m / g.inertia_yy_kgm2;
  Mat<2, 2> A;
  A << -Z * d.C_L_alpha, 1.0, M * d.C_m_alpha, M * d.C_m_q * g.chord_m / (2.0 * V);
  const Vec<2> B(-Z * d.C_L_delta_e, M * d.C_m_delta_e);
  const ShortPeriodStateSpace ss = short_period_state_space(p.aircraft);
  EXPECT_LT((ss.A - A).norm(), 1e-12 * A.norm());
  EXPECT_LT((ss.B - B).norm(), 1e-12 * B.norm());

  const Vec<2> x_ss = -A.partialPivLu().solve(B * step_rad);
  std::size_t step_index = 0;
  while (flight.measured[step_index].delta_e_rad == 0.0) ++step_index;
  ASSERT_NEAR(flight.measured[step_index].t_s, 1.0, 1e-9);
  double worst_transient = 0.0;
  for (std::size_t k = step_index; k < flight.truth.size(); ++k) {
    const double tau_s = flight.truth[k].t_s - flight.truth[step_index].t_s;
    const Vec<2> x_exact =
        A.partialPivLu().solve((Mat<2, 2>(A * tau_s).exp() - Mat<2, 2>::Identity()) * B * step_rad);
    const Vec<2> x(flight.truth[k].alpha_rad, flight.truth[k].q_radps);
    worst_transient = std::max(worst_transient, (x - x_exact).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_transient, 1e-6);

  const sim::ShortPeriodTruth& end = flight.truth.back();
  EXPECT_NEAR(end.alpha_rad, x_ss(0), 1e-6);
  EXPECT_NEAR(end.q_radps, x_ss(1), 1e-6);
  EXPECT_EQ(end.alpha_aero_rad, end.alpha_rad);  // still air
  EXPECT_NEAR(flight.measured.back().a_z_mps2,
              -(qS / g.mass_kg) * (d.C_L_alpha * x_ss(0) + d.C_L_delta_e * step_rad), 1e-6);
  std::printf("steady state per rad of δe: α %.4f, q %.4f 1/s; worst transient error %.1e\n",
              x_ss(0) / step_rad, x_ss(1) / step_rad, worst_transient);
}

// GIVEN the Aerosonde WHEN its short-period mode is computed from the derivatives
// (ω_n² = −M_α − Z_α M_q, 2ζω_n = Z_α − M_q) THEN it is the eigenvalue pair of A to 1e-12:
// |λ| = ω_n, −Re λ/|λ| = ζ; ω_n = 10.9 rad/s, ζ = 0.41 (hand calculation, to 1%).
TEST(ShortPeriodSimulator, ModeFromTheDerivativesMatchesTheStateMatrixEigenvalues) {
  const ShortPeriodAircraft aircraft = aerosonde_short_period();
  const ShortPeriodMode mode = short_period_mode(aircraft);
  const Eigen::EigenSolver<Mat<2, 2>> eig(short_period_state_space(aircraft).A);
  for (int i = 0; i < 2; ++i) {
    const std::complex<double> lambda = eig.eigenvalues()(i);
    EXPECT_NEAR(std::abs(lambda), mode.natural_frequency_radps, 1e-12 * mode.natural_frequency_radps);
    EXPECT_NEAR(-lambda.real() / std::abs(lambda), mode.damping_ratio, 1e-12);
    EXPECT_GT(std::abs(lambda.imag()), 0.0);  // underdamped
  }
  EXPECT_NEAR(mode.natural_frequency_radps, 10.91, 0.1);
  EXPECT_NEAR(mode.damping_ratio, 0.409, 0.004);
}

// GIVEN one seed WHEN simulated twice, and with the turbulence off THEN the flights are equal, and
// the sensor noise (measured − truth) is the same with and without turbulence (separate streams).
TEST(ShortPeriodSimulator, IsDeterministicForASeedAndTheTurbulenceHasItsOwnStream) {
  const sim::ShortPeriodFlightParams p = identification_flight(5.0, 50.0, kMilSpecLightW20Mps, 3);
  const sim::ShortPeriodFlight a = sim::simulate_short_period(p), b = sim::simulate_short_period(p);
  sim::ShortPeriodFlightParams still = p;
  still.turbulence.wind_speed_20ft_mps = 0.0;
  const sim::ShortPeriodFlight c = sim::simulate_short_period(still);
  ASSERT_EQ(a.measured.size(), 250u);
  double gust_rms = 0.0;
  for (std::size_t k = 0; k < a.measured.size(); ++k) {
    EXPECT_EQ(a.measured[k].alpha_rad, b.measured[k].alpha_rad);
    EXPECT_EQ(a.measured[k].a_z_mps2, b.measured[k].a_z_mps2);
    EXPECT_NEAR(a.measured[k].q_radps - a.truth[k].q_radps, c.measured[k].q_radps - c.truth[k].q_radps,
                1e-15);
    gust_rms += a.truth[k].vertical_gust_mps * a.truth[k].vertical_gust_mps;
  }
  EXPECT_GT(std::sqrt(gust_rms / 250.0), 0.1);  // the turbulence is on
}

// GIVEN a 20 s flight at 50 Hz in light turbulence (W20 = 0.5 m/s: σ_w = 0.05 m/s, a fifteenth of
// MIL-F-8785C's "light"; the next tests go there) WHEN each estimator runs from 70% of the truth
// THEN every derivative is within 5% of the truth and within 3σ. C_Lδe, whose lift is a few
// percent of C_Lα α_a's, is the least identified (σ ≈ 1.6%; 5% is ~3σ); measured, seed 1:
// see the printout. The filters' histories run every 0.1 s, their σ shrinking from the prior's.
TEST(ShortPeriodIdentification, EveryEstimatorRecoversTheDerivativesOnALightTurbulenceFlight) {
  const sim::ShortPeriodFlightParams p = identification_flight(20.0, 50.0, 0.5, 1);
  const sim::ShortPeriodFlight flight = sim::simulate_short_period(p);
  for (const Identification& id : identify_with_every_estimator(p, flight)) {
    print(id);
    EXPECT_EQ(id.model, "fixed_wing");
    ASSERT_EQ(id.parameters.size(), 5u);
    for (const IdentifiedParameter& q : id.parameters) {
      EXPECT_LT(std::abs(relative_error(q)), 0.05) << id.method << " " << q.name;
      EXPECT_LT(std::abs(normalised_error(q)), 3.0) << id.method << " " << q.name;
    }
    EXPECT_GT(id.cost_s, 0.0);
    if (id.method == "output_error") {
      EXPECT_TRUE(id.history.empty());
      continue;
    }
    ASSERT_GE(id.history.size(), 200u);
    EXPECT_NEAR(id.history[1].t_s - id.history[0].t_s, 0.1, 1e-9);
    EXPECT_EQ(id.history.back().t_s, flight.measured.back().t_s);
    for (std::size_t j = 0; j < 5; ++j) {
      EXPECT_EQ(id.history.back().estimate[j], id.parameters[j].estimate);
      EXPECT_LT(id.history.back().sigma[j], 0.2 * id.history.front().sigma[j]) << id.method << " " << j;
    }
  }
}

// GIVEN 20 flights (seeds 1..20) of 8 s at 25 Hz in the same light turbulence WHEN each
// estimator runs THEN for every derivative and estimator the 95% interval estimate ± 1.96σ holds
// the truth in at least 16 of the 20 (0.8). A consistent estimator covers 19 on average and
// falls below 16 with probability 0.26% (binomial, p = 0.95); one whose σ is half the true
// spread covers 67% and still passes with probability 17%, so 20 flights catch gross
// overconfidence only: output error's white-residual Cramér–Rao bound, 1.6× too small on C_mα,
// passes here (16 of 20, measured) though it fails on 20 s flights at 50 Hz (11 of 20), where
// more samples fall within a gust's correlation time. Short flights at 25 Hz keep the
// test fast under -O0 ASan; the filters integrate the 0.04 s step by RK4 and map the noise
// through the dynamics (see the .cpp), so the low rate costs no consistency. Measured: printout.
TEST(ShortPeriodIdentification, NinetyFivePercentIntervalsCoverTheTruthOverTwentyFlights) {
  constexpr int kFlights = 20;
  std::vector<std::array<int, 5>> covered;  // per estimator, per derivative
  std::vector<std::string> methods;
  for (int seed = 1; seed <= kFlights; ++seed) {
    const sim::ShortPeriodFlightParams p =
        identification_flight(8.0, 25.0, 0.5, static_cast<std::uint64_t>(seed));
    const std::vector<Identification> ids = identify_with_every_estimator(p, sim::simulate_short_period(p));
    covered.resize(ids.size(), std::array<int, 5>{});
    methods.resize(ids.size());
    for (std::size_t e = 0; e < ids.size(); ++e) {
      methods[e] = ids[e].method;
      for (std::size_t j = 0; j < 5; ++j)
        covered[e][j] += std::abs(normalised_error(ids[e].parameters[j])) <= 1.96;
    }
  }
  for (std::size_t e = 0; e < covered.size(); ++e) {
    std::printf("%-12s covered of %d:", methods[e].c_str(), kFlights);
    for (int j = 0; j < 5; ++j) std::printf(" %2d", covered[e][j]);
    std::printf("  (C_L_alpha C_L_delta_e C_m_alpha C_m_q C_m_delta_e)\n");
    for (int j = 0; j < 5; ++j) EXPECT_GE(covered[e][j], 16) << methods[e] << " parameter " << j;
  }
}

// GIVEN a 30 s flight at 25 Hz in MIL-F-8785C light turbulence (σ_w = 0.77 m/s: α_a gets ±0.4°
// from the gusts, twice the vane's noise) WHEN identified THEN
// - EKF and UKF, which carry the turbulence as process noise, hold every derivative within 3σ and
//   C_Lα, C_mα, C_mq, C_mδe within 5% (C_Lδe's σ is ≈ 5% here: its lift is swamped);
// - output error, which cannot tell the gusts' response from a model error, is within 3σ of its
//   coloured-residual σ, which exceeds the white-residual Cramér–Rao bound (scaled by the residual
//   variance) by at least 1.2 times for every derivative (measured 1.3–2.3×; that bound puts
//   C_mα 3.5σ off here, and at 100 Hz, where more samples fall in a gust's correlation time, the
//   ratio is 2.7–4.9× and its z reach 9). Output error's errors, 2–4%, are the turbulence's.
// Not asserted, measured: over 100 flights like this (25–100 Hz) EKF and UKF each diverge in 0–4
// — in the first second, before any elevator input, the gusts drive C_Lα through zero, where
// a_z's Jacobian in α_a vanishes, and the filter turns overconfident (NIS > 100). The iterated
// EKF is biased here (C_Lα +2.2%, 4σ, on this flight; +7%, 17σ, over 60 s at 100 Hz), and so
// left out: re-linearising at the posterior puts the sample's own vane noise into a_z's
// regressor C_Lα·α_a (errors in variables; the bias grows as the vane's variance).
TEST(ShortPeriodIdentification,
     InMilSpecLightTurbulenceTheFiltersStayConsistentAndOutputErrorNeedsColouredResiduals) {
  const sim::ShortPeriodFlightParams p = identification_flight(30.0, 25.0, kMilSpecLightW20Mps, 1);
  const sim::ShortPeriodFlight flight = sim::simulate_short_period(p);
  const ShortPeriodDerivatives& truth = p.aircraft.derivatives;
  const ShortPeriodPrior prior = relative_prior(initial_guess(truth), 0.5);
  const ShortPeriodGeometry& g = p.aircraft.geometry;
  for (const Identification& id :
       {identify_short_period_ekf(flight.measured, g, prior, filter_options(p), truth),
        identify_short_period_ukf(flight.measured, g, prior, filter_options(p), truth)}) {
    print(id);
    for (const IdentifiedParameter& q : id.parameters) {
      EXPECT_LT(std::abs(normalised_error(q)), 3.0) << id.method << " " << q.name;
      if (q.name != "C_L_delta_e") {
        EXPECT_LT(std::abs(relative_error(q)), 0.05) << id.method << " " << q.name;
      }
    }
  }
  OutputErrorOptions white = output_error_options(p);
  white.residual_correlation_window_s = 0.0;
  const Identification coloured = identify_short_period_output_error(flight.measured, g, initial_guess(truth),
                                                                     output_error_options(p), truth);
  Identification plain =
      identify_short_period_output_error(flight.measured, g, initial_guess(truth), white, truth);
  plain.method = "oe_white_crb";
  print(coloured);
  print(plain);
  for (std::size_t j = 0; j < 5; ++j) {
    EXPECT_EQ(coloured.parameters[j].estimate, plain.parameters[j].estimate);
    EXPECT_LT(std::abs(normalised_error(coloured.parameters[j])), 3.0) << coloured.parameters[j].name;
    EXPECT_GT(coloured.parameters[j].sigma, 1.2 * plain.parameters[j].sigma) << coloured.parameters[j].name;
  }
}

// GIVEN a flight without elevator input, the turbulence its only excitation WHEN identified by
// the EKF THEN the control derivatives keep (at least) their prior σ — δe ≡ 0, so neither the
// dynamics nor a_z depend on them: the covariance says they are not identified — while the
// gusts identify C_mα (σ below a fifth of the prior's; measured a tenth). Output error's
// information matrix is singular there: every σ is reported infinite.
TEST(ShortPeriodIdentification, WithoutElevatorInputTheControlDerivativesStayUnidentified) {
  sim::ShortPeriodFlightParams p = identification_flight(15.0, 25.0, kMilSpecLightW20Mps, 2);
  p.manoeuvres.clear();
  const sim::ShortPeriodFlight flight = sim::simulate_short_period(p);
  const ShortPeriodDerivatives& truth = p.aircraft.derivatives;
  const ShortPeriodPrior prior = relative_prior(initial_guess(truth), 0.5);
  const Identification id =
      identify_short_period_ekf(flight.measured, p.aircraft.geometry, prior, filter_options(p), truth);
  print(id);
  EXPECT_GE(id.parameters[4].sigma, 0.99 * prior.sigma.C_m_delta_e);
  EXPECT_GE(id.parameters[1].sigma, 0.99 * prior.sigma.C_L_delta_e);
  EXPECT_LT(id.parameters[2].sigma, 0.2 * prior.sigma.C_m_alpha);
  const Identification oe = identify_short_period_output_error(
      flight.measured, p.aircraft.geometry, initial_guess(truth), output_error_options(p), truth);
  for (const IdentifiedParameter& q : oe.parameters)
    EXPECT_EQ(q.sigma, std::numeric_limits<double>::infinity());
  // Equation error: δe ≡ 0 is a zero regressor, so the control derivatives keep the RLS prior.
  const EquationErrorOptions eo = equation_error_options(p);
  const Identification rls =
      identify_short_period_equation_error(flight.measured, p.aircraft.geometry, eo, truth);
  for (const std::size_t j : {1u, 4u}) {
    EXPECT_EQ(rls.parameters[j].estimate, 0.0) << rls.parameters[j].name;
    EXPECT_NEAR(rls.parameters[j].sigma, eo.prior_sigma, 1e-9 * eo.prior_sigma) << rls.parameters[j].name;
  }
}

// Success when `f` throws std::invalid_argument whose message contains `text`.
testing::AssertionResult throws_naming(const std::function<void()>& f, const std::string& text) {
  std::string message;
  try {
    f();
  } catch (const std::invalid_argument& e) {
    message = e.what();
  }
  if (message.find(text) != std::string::npos) return testing::AssertionSuccess();
  return testing::AssertionFailure() << "expected std::invalid_argument naming '" << text << "', got '"
                                     << message << "'";
}

// GIVEN a record with a NaN, an empty or 1-sample record, time that does not increase, a
// negative noise σ or a zero chord WHEN identified THEN each estimator throws
// std::invalid_argument naming the sample and field (no partial result, no crash).
TEST(ShortPeriodIdentification, BadRecordsAndOptionsThrowNamingTheSampleAndField) {
  const sim::ShortPeriodFlightParams p = identification_flight(2.0, 25.0, 0.0, 1);
  const sim::ShortPeriodFlight flight = sim::simulate_short_period(p);
  const ShortPeriodDerivatives guess = initial_guess(p.aircraft.derivatives);
  const ShortPeriodPrior prior = relative_prior(guess, 0.5);
  using Record = std::vector<ShortPeriodMeasurement>;
  using Estimator =
      std::function<void(const Record&, const ShortPeriodGeometry&, const ShortPeriodSensorNoise&)>;
  const std::vector<std::pair<const char*, Estimator>> estimators = {
      {"ekf",
       [&](const Record& r, const ShortPeriodGeometry& g, const ShortPeriodSensorNoise& n) {
         ShortPeriodFilterOptions o = filter_options(p);
         o.noise = n;
         identify_short_period_ekf(r, g, prior, o);
       }},
      {"ukf",
       [&](const Record& r, const ShortPeriodGeometry& g, const ShortPeriodSensorNoise& n) {
         ShortPeriodFilterOptions o = filter_options(p);
         o.noise = n;
         identify_short_period_ukf(r, g, prior, o);
       }},
      {"output error",
       [&](const Record& r, const ShortPeriodGeometry& g, const ShortPeriodSensorNoise& n) {
         OutputErrorOptions o = output_error_options(p);
         o.noise = n;
         identify_short_period_output_error(r, g, guess, o);
       }},
      {"equation error",
       [&](const Record& r, const ShortPeriodGeometry& g, const ShortPeriodSensorNoise& n) {
         EquationErrorOptions o = equation_error_options(p);
         o.noise = n;
         identify_short_period_equation_error(r, g, o);
       }},
  };
  Record with_nan = flight.measured;
  with_nan[3].alpha_rad = std::numeric_limits<double>::quiet_NaN();
  Record backwards = flight.measured;
  backwards[5].t_s = backwards[4].t_s;
  ShortPeriodSensorNoise negative = p.noise;
  negative.q_sigma_radps = -0.01;
  ShortPeriodGeometry no_chord = p.aircraft.geometry;
  no_chord.chord_m = 0.0;
  const ShortPeriodGeometry& g = p.aircraft.geometry;
  for (const auto& estimator : estimators) {
    SCOPED_TRACE(estimator.first);
    const Estimator& run = estimator.second;  // (a structured binding cannot be captured in C++20)
    EXPECT_TRUE(throws_naming([&] { run(with_nan, g, p.noise); }, "sample 3: alpha_rad is not finite"));
    EXPECT_TRUE(throws_naming([&] { run({}, g, p.noise); }, "at least 2 samples"));
    EXPECT_TRUE(throws_naming([&] { run({flight.measured[0]}, g, p.noise); }, "at least 2 samples"));
    EXPECT_TRUE(throws_naming([&] { run(backwards, g, p.noise); }, "sample 5: t_s does not increase"));
    EXPECT_TRUE(throws_naming([&] { run(flight.measured, g, negative); }, "noise.q_sigma_radps"));
    EXPECT_TRUE(throws_naming([&] { run(flight.measured, no_chord, p.noise); }, "known_geometry: chord_m"));
  }
  ShortPeriodFilterOptions no_history = filter_options(p);
  no_history.history_interval_s = 0.0;
  EXPECT_TRUE(throws_naming([&] { identify_short_period_ekf(flight.measured, g, prior, no_history); },
                            "history_interval_s"));
  // Equation error also needs the low-pass's kernel, ±2/f_c s = ±13 samples at 4 Hz and 25 Hz,
  // and 5 samples more; and a positive cutoff.
  const EquationErrorOptions eo = equation_error_options(p);
  const Record short_record(flight.measured.begin(), flight.measured.begin() + 30);
  EXPECT_TRUE(throws_naming([&] { identify_short_period_equation_error(short_record, g, eo); },
                            "the record has 30 samples; the 4.000000 Hz low-pass needs at least 31"));
  EXPECT_NO_THROW(identify_short_period_equation_error(
      Record(flight.measured.begin(), flight.measured.begin() + 31), g, eo));
  EquationErrorOptions no_cutoff = eo;
  no_cutoff.low_pass_cutoff_hz = 0.0;
  EXPECT_TRUE(throws_naming([&] { identify_short_period_equation_error(flight.measured, g, no_cutoff); },
                            "low_pass_cutoff_hz"));
  EXPECT_TRUE(throws_naming([&] { short_period_equation_error_regression(with_nan, g, eo); },
                            "sample 3: alpha_rad is not finite"));
}

// GIVEN a noise-free 20 s flight at 50 Hz in still air WHEN identified by equation error THEN the
// lift derivatives are exact to 1e-8 (a_z is eq. (2) of the vane's α_a and δe at the sample:
// measured 1e-9, rounding and the diffuse prior) and the moment derivatives to 1e-4 (the only
// approximation is the cubic interval means of α_a and q, (11/720)(ω_nΔt)⁴ = 3.5e-5 at the short
// period; measured ≤ 2.5e-5). The nominal sensor σ weight the rows only.
TEST(ShortPeriodEquationError, OnNoiseFreeDataTheDerivativesAreExactToTheIntervalQuadrature) {
  sim::ShortPeriodFlightParams p = identification_flight(20.0, 50.0, 0.0, 1);
  p.noise = {0.0, 0.0, 0.0};
  const sim::ShortPeriodFlight flight = sim::simulate_short_period(p);
  const Identification id = identify_short_period_equation_error(
      flight.measured, p.aircraft.geometry, EquationErrorOptions{}, p.aircraft.derivatives);
  print(id);
  EXPECT_EQ(id.method, "rls");
  EXPECT_EQ(id.model, "fixed_wing");
  ASSERT_EQ(id.parameters.size(), 5u);
  for (std::size_t j = 0; j < 5; ++j)
    EXPECT_LT(std::abs(relative_error(id.parameters[j])), j < 2 ? 1e-8 : 1e-4) << id.parameters[j].name;
}

// GIVEN the shipped config's flight (identify/fixed_wing.toml: 30 s at 50 Hz, W20 = 0.5 m/s, the
// vane 0.2°, gyro 0.5°/s, a_z 0.05 m/s²), seeds 1–5, WHEN identified by equation error THEN
// - every derivative is within the largest error measured over 400 flights (seeds 1–400), with a
//   margin: C_Lα 1.5% (< 2%), C_Lδe 17% (< 20%), C_mα 1.5% (< 2%), C_mq 3.6% (< 5%), C_mδe
//   1.7% (< 2.5%). Over those 400, RMS 0.52, 5.6, 0.55, 1.3, 0.57% — 3–4 times the EKF's and
//   output error's (100 flights): the equation's regressors carry the vane's noise (σ_α C_Lα is
//   6 times a_z's noise in C_L), which the state-space methods filter through the dynamics;
// - the 95% intervals hold the truth in at least 19 of the 25 (measured 22), and every |z| < 4.5
//   (seeds 1–5: ≤ 2.9; the 400 flights' largest 4.4). Over the 400 the spread of z is 1.02–1.08
//   (σ is right for the random error) but C_Lα and C_mα are attenuated by 0.3% (mean z ∓0.8),
//   the vane's noise in α_a (errors in variables), so they are covered in 85% of flights, the
//   other three in 93–94%;
// - the coloured-residual σ is at least twice the white-residual one (window 0; measured
//   2.3–2.4× at least over the 400): the low-pass correlates the residuals over ~1/f_c;
// - without the low-pass (cutoff at Nyquist) the bias is plain: C_Lα below −1% on every seed
//   (over the 400: −3.3 … −1.2%, ~5σ), against ≤ 0.7% with it;
// - the history runs every 0.1 s from the first complete rows to the last sample, whose estimate
//   is the result, the σ falling to a fifth of the first sample's.
TEST(ShortPeriodEquationError, OnTheShippedConfigFlightTheErrorsAndCoverageAreAsMeasured) {
  const std::array<double, 5> max_relative_error = {0.02, 0.20, 0.02, 0.05, 0.025};
  int covered = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const sim::ShortPeriodFlightParams p = identification_flight(30.0, 50.0, 0.5, seed);
    const sim::ShortPeriodFlight flight = sim::simulate_short_period(p);
    const ShortPeriodGeometry& g = p.aircraft.geometry;
    const ShortPeriodDerivatives& truth = p.aircraft.derivatives;
    const EquationErrorOptions o = equation_error_options(p);
    EquationErrorOptions white = o, unfiltered = o;
    white.residual_correlation_window_s = 0.0;
    unfiltered.low_pass_cutoff_hz = 25.0;
    const Identification id = identify_short_period_equation_error(flight.measured, g, o, truth);
    const Identification id_white = identify_short_period_equation_error(flight.measured, g, white, truth);
    const Identification id_raw = identify_short_period_equation_error(flight.measured, g, unfiltered, truth);
    print(id);
    for (std::size_t j = 0; j < 5; ++j) {
      const IdentifiedParameter& q = id.parameters[j];
      EXPECT_LT(std::abs(relative_error(q)), max_relative_error[j]) << "seed " << seed << " " << q.name;
      EXPECT_LT(std::abs(normalised_error(q)), 4.5) << "seed " << seed << " " << q.name;
      covered += std::abs(normalised_error(q)) <= 1.96;
      EXPECT_EQ(id_white.parameters[j].estimate, q.estimate);
      EXPECT_GT(q.sigma, 2.0 * id_white.parameters[j].sigma) << "seed " << seed << " " << q.name;
    }
    EXPECT_LT(relative_error(id_raw.parameters[0]), -0.01) << "seed " << seed;
    if (seed == 1) {
      ASSERT_GE(id.history.size(), 280u);
      EXPECT_NEAR(id.history[1].t_s - id.history[0].t_s, 0.1, 1e-9);
      EXPECT_EQ(id.history.back().t_s, flight.measured.back().t_s);
      for (std::size_t j = 0; j < 5; ++j) {
        EXPECT_EQ(id.history.back().estimate[j], id.parameters[j].estimate);
        EXPECT_LT(id.history.back().sigma[j], 0.2 * id.history.front().sigma[j]) << j;
      }
    }
  }
  EXPECT_GE(covered, 19);
  std::printf("covered %d of 25\n", covered);
}

// GIVEN a 20 s flight at 50 Hz in light turbulence WHEN its equation-error rows are fused by the
// RLS THEN the estimates equal the batch normal-equation solution of the same rows with the same
// prior, (XᵀX/σ² + I/σ₀²)⁻¹ Xᵀy/σ², to 1e-9 relative, and plain least squares (XᵀX)⁻¹Xᵀy to 1e-6
// (the diffuse prior's pull); with white residuals assumed (window 0), σ² is the least-squares
// s² (XᵀX)⁻¹, s² = RSS/N, to 1e-6.
TEST(ShortPeriodEquationError, RecursiveLeastSquaresEqualsTheBatchNormalEquations) {
  const sim::ShortPeriodFlightParams p = identification_flight(20.0, 50.0, 0.5, 1);
  const sim::ShortPeriodFlight flight = sim::simulate_short_period(p);
  EquationErrorOptions o = equation_error_options(p);
  o.residual_correlation_window_s = 0.0;
  const ShortPeriodGeometry& g = p.aircraft.geometry;
  const Identification id = identify_short_period_equation_error(flight.measured, g, o);
  const ShortPeriodEquationErrorRegression rows =
      short_period_equation_error_regression(flight.measured, g, o);
  const auto check = [&](const auto& equation, std::size_t first) {
    const Eigen::MatrixXd X = equation.regressors;
    const Eigen::VectorXd& y = equation.response;
    const auto n_params = X.cols();
    const double w = 1.0 / (equation.sigma * equation.sigma);
    const Eigen::MatrixXd XtX = X.transpose() * X;
    const Eigen::MatrixXd prior_information =
        Eigen::MatrixXd::Identity(n_params, n_params) / (o.prior_sigma * o.prior_sigma);
    const Eigen::VectorXd with_prior = (w * XtX + prior_information).ldlt().solve(w * X.transpose() * y);
    const Eigen::VectorXd plain = XtX.ldlt().solve(X.transpose() * y);
    const double s2 = (y - X * plain).squaredNorm() / static_cast<double>(y.size());
    const Eigen::VectorXd ls_sigma =
        (s2 * XtX.ldlt().solve(Eigen::MatrixXd::Identity(n_params, n_params))).diagonal().cwiseSqrt();
    for (Eigen::Index j = 0; j < n_params; ++j) {
      const IdentifiedParameter& q = id.parameters[first + static_cast<std::size_t>(j)];
      EXPECT_NEAR(q.estimate, with_prior(j), 1e-9 * std::abs(with_prior(j))) << q.name;
      EXPECT_NEAR(q.estimate, plain(j), 1e-6 * std::abs(plain(j))) << q.name;
      EXPECT_NEAR(q.sigma, ls_sigma(j), 1e-6 * ls_sigma(j)) << q.name;
      std::printf("%-12s rls − batch %+.1e, − plain LS %+.1e (relative)\n", q.name.c_str(),
                  q.estimate / with_prior(j) - 1.0, q.estimate / plain(j) - 1.0);
    }
  };
  ASSERT_EQ(rows.lift.regressors.rows(), static_cast<Eigen::Index>(rows.lift.complete_at.size()));
  check(rows.lift, 0);
  check(rows.moment, 2);
}

// GIVEN simulator parameters with a negative σ, a non-positive mass, wing area, J_y, airspeed or
// rate, or a physics rate that is not a multiple of the sample rate WHEN simulated THEN it throws
// std::invalid_argument naming the field.
TEST(ShortPeriodSimulator, BadParametersThrowNamingTheField) {
  const auto simulate_with = [](const std::function<void(sim::ShortPeriodFlightParams&)>& spoil) {
    return [spoil] {
      sim::ShortPeriodFlightParams p;
      p.duration_s = 1.0;
      spoil(p);
      sim::simulate_short_period(p);
    };
  };
  const std::vector<std::pair<std::string, std::function<void(sim::ShortPeriodFlightParams&)>>> cases = {
      {"noise.alpha_sigma_rad", [](auto& p) { p.noise.alpha_sigma_rad = -1e-3; }},
      {"noise.a_z_sigma_mps2", [](auto& p) { p.noise.a_z_sigma_mps2 = -0.1; }},
      {"mass_kg", [](auto& p) { p.aircraft.geometry.mass_kg = 0.0; }},
      {"wing_area_m2", [](auto& p) { p.aircraft.geometry.wing_area_m2 = -0.5; }},
      {"inertia_yy_kgm2", [](auto& p) { p.aircraft.geometry.inertia_yy_kgm2 = 0.0; }},
      {"airspeed_mps", [](auto& p) { p.aircraft.geometry.airspeed_mps = -25.0; }},
      {"sample_rate_hz", [](auto& p) { p.sample_rate_hz = 0.0; }},
      {"physics_rate_hz", [](auto& p) { p.physics_rate_hz = 150.0; }},
      {"duration_s", [](auto& p) { p.duration_s = std::numeric_limits<double>::quiet_NaN(); }},
  };
  for (const auto& [field, spoil] : cases) EXPECT_TRUE(throws_naming(simulate_with(spoil), field));
  EXPECT_NO_THROW(simulate_with([](auto&) {})());
}

}  // namespace test_short_period
}  // namespace uavkf::sysid
