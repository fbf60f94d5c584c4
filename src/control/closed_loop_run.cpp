#include "uavkf/control/closed_loop_run.hpp"

#include <cmath>
#include <memory>
#include <numbers>

#include "uavkf/eval/attitude_error.hpp"

namespace uavkf::control {

std::string to_string(ControlLaw law) {
  switch (law) {
    case ControlLaw::CascadedPid:
      return "PID";
    case ControlLaw::Lqr:
      return "LQR";
    case ControlLaw::SlidingMode:
      return "sliding mode";
  }
  return "?";
}

std::string to_string(FeedbackSource feedback) {
  switch (feedback) {
    case FeedbackSource::Truth:
      return "truth";
    case FeedbackSource::InsEkf:
      return "EKF";
    case FeedbackSource::InsUkf:
      return "UKF";
    case FeedbackSource::Ahrs:
      return "AHRS";
  }
  return "?";
}

namespace {

std::unique_ptr<sim::Controller> make_law(const ClosedLoopOptions& o, const sim::SimulationConfig& c,
                                          const sim::QuadrotorParams& model) {
  switch (o.law) {
    case ControlLaw::CascadedPid:
      return std::make_unique<sim::FlightController>(sim::QuadrotorDynamics(model), c.gains);
    case ControlLaw::Lqr:
      return std::make_unique<HoverLqrController>(model, 1.0 / c.physics_rate_hz, o.lqr);
    case ControlLaw::SlidingMode:
      return std::make_unique<SlidingModeController>(model, o.sliding_mode, c.gains);
  }
  return nullptr;
}

std::unique_ptr<sim::StateFeedback> make_feedback(const ClosedLoopOptions& o,
                                                  const sim::SimulationConfig& c) {
  const sim::QuadrotorState& preflight = c.initial;
  // The estimators are told the place's magnetic declination (the flight's), as a flight
  // controller looks it up from its position.
  InsFeedbackParams ins = o.ins;
  ins.ins.declination_rad = c.mag.declination_rad;
  switch (o.feedback) {
    case FeedbackSource::Truth:
      return nullptr;
    case FeedbackSource::InsEkf:
      return std::make_unique<InsEkfFeedback>(preflight, ins);
    case FeedbackSource::InsUkf:
      return std::make_unique<InsUkfFeedback>(preflight, ins);
    case FeedbackSource::Ahrs: {
      nav::KalmanAhrsParams ahrs;
      ahrs.declination_rad = c.mag.declination_rad;
      return std::make_unique<AhrsFeedback>(preflight, ahrs);
    }
  }
  return nullptr;
}

void score(ClosedLoopRun& run, const sim::QuadrotorParams& vehicle, double from_s) {
  ClosedLoopMetrics& m = run.metrics;
  const double hover = sim::QuadrotorDynamics(vehicle).hover_rotor_speed();
  double effort = 0.0, variation = 0.0, est_p = 0.0, est_v = 0.0, est_q = 0.0;
  int n = 0, n_var = 0;
  for (std::size_t i = 0; i < run.record.size() && i < run.log.truth.size(); ++i) {
    const sim::ControlSample& r = run.record[i];
    const TruthSample& t = run.log.truth[i];
    if (r.t_s < from_s) continue;
    effort += (r.command_radps.array() - hover).square().mean();
    if (i > 0 && run.record[i - 1].t_s >= from_s) {
      variation += (r.command_radps - run.record[i - 1].command_radps).squaredNorm() / 4.0;
      ++n_var;
    }
    est_p += (r.fed_p_n - t.p_n).squaredNorm();
    est_v += (r.fed_v_n - t.v_n).squaredNorm();
    const double deg = eval::attitude_error(r.fed_q_nb, t.q_nb).total_rad * 180.0 / std::numbers::pi;
    est_q += deg * deg;
    ++n;
  }
  m.scored_samples = n;
  if (n == 0) {  // nothing scored: no figure, rather than a perfect one
    m.tracking_rmse_m = m.peak_error_m = m.control_effort_radps = m.command_variation_radps = NAN;
    m.estimate_rmse_m = m.estimate_velocity_rmse_mps = m.estimate_attitude_rmse_deg = NAN;
    return;
  }
  const WindowError track = tracking_error(run, from_s, INFINITY);
  m.tracking_rmse_m = track.rmse_m;
  m.peak_error_m = track.peak_m;
  m.control_effort_radps = std::sqrt(effort / n);
  m.command_variation_radps = n_var ? std::sqrt(variation / n_var) : 0.0;
  m.estimate_rmse_m = std::sqrt(est_p / n);
  m.estimate_velocity_rmse_mps = std::sqrt(est_v / n);
  m.estimate_attitude_rmse_deg = std::sqrt(est_q / n);
  if (!run.wind_track.empty()) {
    // The horizontal wind estimate against the truth's at the truth samples (the track is per
    // IMU sample; the vertical wind also absorbs a wrong thrust model, so it is not scored).
    double w = 0.0;
    int nw = 0;
    std::size_t j = 0;
    for (const TruthSample& t : run.log.truth) {
      if (t.t_s < from_s) continue;
      while (j + 1 < run.wind_track.size() && run.wind_track[j + 1].t_s <= t.t_s) ++j;
      if (run.wind_track[j].t_s > t.t_s) continue;
      w += (run.wind_track[j].wind_n - t.wind_n).head<2>().squaredNorm();
      ++nw;
    }
    if (nw) m.wind_rmse_mps = std::sqrt(w / nw);
  }
}

}  // namespace

ClosedLoopRun fly_closed_loop(const sim::SimulationConfig& c, const ClosedLoopOptions& o,
                              const std::function<void(double)>& progress) {
  const sim::QuadrotorParams model = o.model.value_or(c.vehicle);
  std::unique_ptr<sim::Controller> law = o.outside_law ? nullptr : make_law(o, c, model);
  sim::Controller* controller = o.outside_law ? o.outside_law : law.get();
  std::unique_ptr<WindFeedForward> feed_forward;
  if (o.wind_feed_forward) {
    feed_forward = std::make_unique<WindFeedForward>(*controller, model, o.wind);
    controller = feed_forward.get();
  }
  std::unique_ptr<FaultTolerantController> fault_tolerant;
  if (o.fault_tolerant) {
    const FaultTolerantParams p{rotor_craft(model), rotor_effectiveness_noise(c.imu, o.rotor_noise),
                                fdi::RotorEffectivenessMethod::TwoStage, o.isolation};
    fault_tolerant = std::make_unique<FaultTolerantController>(*controller, p);
    controller = fault_tolerant.get();
  }
  std::unique_ptr<sim::StateFeedback> feedback = make_feedback(o, c);

  ClosedLoopRun run;
  run.log = sim::simulate(c, sim::ClosedLoop{controller, feedback.get(), &run.record}, progress);
  if (feed_forward) run.wind_track = feed_forward->track();
  if (fault_tolerant) {
    run.rotor_alarms = fault_tolerant->alarms();
    run.metrics.reallocated_at_s = fault_tolerant->reallocated_at_s();
  }
  score(run, c.vehicle, o.score_from_s);
  return run;
}

WindowError tracking_error(const ClosedLoopRun& run, double from_s, double to_s) {
  WindowError w;
  double sq = 0.0, peak = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < run.record.size() && i < run.log.truth.size(); ++i) {
    const double t = run.record[i].t_s;
    if (t < from_s || t >= to_s) continue;
    const double e = (run.log.truth[i].p_n - run.record[i].reference.p_n).norm();
    sq += e * e;
    peak = std::max(peak, e);
    ++n;
  }
  if (n) w = {std::sqrt(sq / n), peak};
  return w;
}

}  // namespace uavkf::control
