#include "scenario/identification_run.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "scenario/simulated_quadrotor.hpp"

namespace uavkf::scenario {
namespace {

double soc_at(const FlightLog& log, double t) {
  for (const TruthSample& s : log.truth)
    if (s.t_s >= t) return s.battery_soc;
  return log.truth.back().battery_soc;
}

IdentificationRun run_battery(const BatteryIdentificationConfig& c, std::uint64_t seed) {
  sim::SimulationConfig flight = c.flight;
  flight.seed = seed;
  const FlightLog log = sim::simulate(flight);
  IdentificationRun r;
  r.samples = log.battery.size();
  r.id = sysid::identify_battery(log.battery, c.prior, c.options, &r.skipped);
  const sim::BatteryParams& truth = flight.battery;
  const double truths[] = {log.truth.back().battery_soc, truth.r0_ohm, truth.r1_ohm, truth.c1_f,
                           truth.capacity_ah};
  for (std::size_t i = 0; i < r.id.parameters.size(); ++i) r.id.parameters[i].truth = truths[i];
  for (const sysid::ConvergenceSample& h : r.id.history)
    if (h.t_s - r.id.history.front().t_s >= c.soc_error_at_s) {
      r.figures["soc_error_at_s"] = h.t_s;
      r.figures["soc_error"] = h.estimate[0] - soc_at(log, h.t_s);
      break;
    }
  return r;
}

IdentificationRun run_quadrotor(const QuadrotorIdentificationConfig& c, std::uint64_t seed) {
  sim::SimulationConfig flight = c.flight;
  flight.seed = seed;
  const FlightLog log = sim::simulate(flight);
  // An excitation that the controller cannot fly loses the vehicle (it falls, at tens of
  // m/s): whatever the estimator then finds is not of this flight.
  double tracking_error = 0.0;
  for (const TruthSample& s : log.truth)
    tracking_error =
        std::max(tracking_error, (s.p_n - sim::reference_at(flight.trajectory, s.t_s).p_n).norm());
  if (tracking_error > 5.0)
    throw std::runtime_error("seed " + std::to_string(seed) + ": the flight leaves its reference by " +
                             std::to_string(std::lround(tracking_error)) +
                             " m: the controller cannot fly this excitation (make the trajectory gentler)");
  IdentificationRun r;
  r.samples = log.imu.size();
  r.figures["tracking_error_max_m"] = tracking_error;
  r.id = sysid::identify_quadrotor(log, c.knowns, c.prior, c.noise, c.options, &r.skipped);
  const auto truths = quadrotor_truth(flight.vehicle);
  for (std::size_t i = 0; i < r.id.parameters.size(); ++i) r.id.parameters[i].truth = truths[i];
  return r;
}

// The filters know the sensors' noise and the turbulence's intensity and scale at the flight's
// altitude (sim/wind.hpp), as a flight-test engineer knows the sensors and the day's air.
IdentificationRun run_fixed_wing(const FixedWingIdentificationConfig& c, const std::string& method,
                                 std::uint64_t seed) {
  sim::ShortPeriodFlightParams flight = c.flight;
  flight.seed = seed;
  const sim::ShortPeriodFlight record = sim::simulate_short_period(flight);
  const ShortPeriodDerivatives& truth = flight.aircraft.derivatives;
  const ShortPeriodDerivatives guess{c.guess_fraction * truth.C_L_alpha, c.guess_fraction * truth.C_L_delta_e,
                                     c.guess_fraction * truth.C_m_alpha, c.guess_fraction * truth.C_m_q,
                                     c.guess_fraction * truth.C_m_delta_e};
  const ShortPeriodGeometry& g = flight.aircraft.geometry;
  IdentificationRun r;
  r.samples = record.measured.size();
  if (method == "output_error") {
    sysid::OutputErrorOptions o;
    o.noise = flight.noise;
    r.id = sysid::identify_short_period_output_error(record.measured, g, guess, o, truth);
    return r;
  }
  if (method == "rls") {  // equation error: needs no guess
    sysid::EquationErrorOptions o;
    o.noise = flight.noise;
    r.id = sysid::identify_short_period_equation_error(record.measured, g, o, truth);
    return r;
  }
  const sim::DrydenScales scales = sim::dryden_scales(flight.turbulence, flight.altitude_m);
  sysid::ShortPeriodFilterOptions o;
  o.noise = flight.noise;
  o.gust_sigma_mps = scales.sigma_mps.z();
  o.gust_length_m = scales.length_m.z();
  o.iterations = method == "iekf" ? 2 : 1;
  const sysid::ShortPeriodPrior prior = sysid::relative_prior(guess, c.relative_sigma);
  r.id = method == "ukf" ? sysid::identify_short_period_ukf(record.measured, g, prior, o, truth)
                         : sysid::identify_short_period_ekf(record.measured, g, prior, o, truth);
  return r;
}

}  // namespace

IdentificationRun run_identification(const IdentificationConfig& config, std::uint64_t seed) {
  if (config.model == "battery") return run_battery(config.battery, seed);
  if (config.model == "fixed_wing") return run_fixed_wing(config.fixed_wing, config.method, seed);
  return run_quadrotor(config.quadrotor, seed);
}

}  // namespace uavkf::scenario
