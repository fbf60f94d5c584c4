#include "uavkf/sysid/battery_soc.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "uavkf/filters/adaptive/sage_husa_noise.hpp"
#include "uavkf/filters/ekf.hpp"
#include "uavkf/filters/rts_smoother.hpp"
#include "uavkf/filters/ukf.hpp"

namespace uavkf::sysid {
namespace {

using SocState = Vec<6>;  // SOC, V1 (V), ln R0, ln R1, ln τ1, ln Q (Ah)
enum : int { kSoc, kV1, kLnR0, kLnR1, kLnTau, kLnQ };

// The UKF's sigma points at ±α√n σ: α = 1 put them at ±2.45σ, which for the prior's SOC
// (0.6 ± 0.3) is −0.13 and 1.33, past both ends of the OCV table, and for a log-parameter of
// σ 0.7 a factor 5.5 off. α = 0.5 (±1.22σ) samples where the model is locally what it is at
// the mean. Measured while this was built, on the 60 flights of `uavkf identify
// identify/battery.toml --monte-carlo 60`: the flights with every parameter within 5% and 3σ
// went from 23 to 43.
constexpr double kUkfAlpha = 0.5;

// The discrete Thevenin model over one step with the measured current held (eq. in the header).
struct TheveninProcess {
  using State = sysid::SocState;
  double current_a = 0.0;  // measured, held over the step
  double current_sigma_a = 0.0;
  double random_walk = 0.0;
  double r1_ohm = 0.0, tau1_s = 1.0;  // the present estimates, for Q

  double capacity_ah = 1.0;  // the present estimate, for Q

  template <class T>
  VecT<T, 6> operator()(const VecT<T, 6>& x, double dt) const {
    using std::exp;
    VecT<T, 6> y = x;
    y(kSoc) = x(kSoc) - current_a * dt / (3600.0 * exp(x(kLnQ)));
    const T a = exp(-dt / exp(x(kLnTau)));
    y(kV1) = a * x(kV1) + (1.0 - a) * exp(x(kLnR1)) * current_a;
    return y;
  }
  Mat<6, 6> Q(double dt) const {
    Mat<6, 6> q = Mat<6, 6>::Zero();
    const double soc_sigma = current_sigma_a * dt / (3600.0 * capacity_ah);
    const double v1_sigma = (1.0 - std::exp(-dt / tau1_s)) * r1_ohm * current_sigma_a;
    q(kSoc, kSoc) = soc_sigma * soc_sigma;
    q(kV1, kV1) = v1_sigma * v1_sigma;
    for (int i = kLnR0; i <= kLnQ; ++i) q(i, i) = random_walk * random_walk * dt;
    // The same current error moves SOC and V1: their noise is correlated (sign: I up, both down/up).
    q(kSoc, kV1) = q(kV1, kSoc) = -soc_sigma * v1_sigma;
    return q;
  }
};

// One cell's OCV for the estimator: the table inside [0, 1], its end segments continued outside.
// The table itself clamps (cell_ocv_v: flat past either end), so an SOC estimate or a UKF sigma
// point outside [0, 1] saw a voltage that did not depend on the SOC; continuing the slopes
// keeps the measurement's sensitivity there. Inside [0, 1] it is the table, so the estimator's
// model stays the simulator's.
template <class T>
T cell_ocv_extended_v(const OcvTable& table, const T& soc) {
  double s;
  if constexpr (requires { soc.value(); }) {
    s = soc.value();
  } else {
    s = soc;
  }
  const std::size_t n = table.soc.size();
  if (s < 0.0)
    return table.cell_v[0] + soc * ((table.cell_v[1] - table.cell_v[0]) / (table.soc[1] - table.soc[0]));
  if (s > 1.0)
    return table.cell_v[n - 1] + (soc - 1.0) * ((table.cell_v[n - 1] - table.cell_v[n - 2]) /
                                                (table.soc[n - 1] - table.soc[n - 2]));
  return cell_ocv_v(table, soc);
}

struct TerminalVoltage {
  static constexpr int kDim = 1;
  const OcvTable* ocv = nullptr;
  int cells = 1;
  double current_a = 0.0;

  template <class T>
  VecT<T, 1> operator()(const VecT<T, 6>& x) const {
    using std::exp;
    VecT<T, 1> v;
    v(0) =
        static_cast<double>(cells) * cell_ocv_extended_v(*ocv, x(kSoc)) - current_a * exp(x(kLnR0)) - x(kV1);
    return v;
  }
};

void require(bool ok, const char* field, const char* why) {
  if (!ok) throw std::invalid_argument(std::string("battery prior: ") + field + ": " + why);
}

void check(const TheveninPrior& p) {
  require(p.cells >= 1, "cells", "must be >= 1");
  require(p.ocv.soc.size() >= 2 && p.ocv.soc.size() == p.ocv.cell_v.size(), "ocv",
          "needs >= 2 breakpoints and one voltage per breakpoint");
  require(p.ocv.soc.front() == 0.0 && p.ocv.soc.back() == 1.0, "ocv.soc", "must run from 0 to 1");
  for (std::size_t i = 1; i < p.ocv.soc.size(); ++i) {
    require(p.ocv.soc[i] > p.ocv.soc[i - 1], "ocv.soc", "must be strictly increasing");
    require(p.ocv.cell_v[i] > p.ocv.cell_v[i - 1], "ocv.cell_v", "must be strictly increasing");
  }
  require(p.soc >= 0.0 && p.soc <= 1.0, "soc", "must be in [0, 1]");
  const auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  require(positive(p.soc_sigma), "soc_sigma", "must be > 0");
  require(positive(p.v1_sigma_v), "v1_sigma_v", "must be > 0");
  for (const auto& [q, name] : {std::pair{p.r0_ohm, "r0_ohm"},
                                {p.r1_ohm, "r1_ohm"},
                                {p.tau1_s, "tau1_s"},
                                {p.capacity_ah, "capacity_ah"}})
    require(positive(q.median) && positive(q.log_sigma), name, "median and log_sigma must be > 0");
  require(positive(p.voltage_sigma_v), "voltage_sigma_v", "must be > 0");
  require(p.current_sigma_a >= 0.0 && std::isfinite(p.current_sigma_a), "current_sigma_a", "must be >= 0");
  require(p.parameter_random_walk >= 0.0 && std::isfinite(p.parameter_random_walk), "parameter_random_walk",
          "must be >= 0");
}

bool usable(const BatterySample& s, double previous_t) {
  return std::isfinite(s.t_s) && std::isfinite(s.voltage_v) && std::isfinite(s.current_a) &&
         s.voltage_v >= 0.0 && s.t_s > previous_t;
}

// A positive parameter estimated as its logarithm: the median e^μ, σ by the delta method.
std::pair<double, double> from_log(double mu, double var) {
  return {std::exp(mu), std::exp(mu) * std::sqrt(var)};
}

void record(const Gaussian<SocState>& b, double t, bool parameters, Identification& out) {
  const auto [r0, r0_s] = from_log(b.mean(kLnR0), b.cov(kLnR0, kLnR0));
  const auto [r1, r1_s] = from_log(b.mean(kLnR1), b.cov(kLnR1, kLnR1));
  // ln C1 = ln τ1 − ln R1.
  const auto [c1, c1_s] = from_log(b.mean(kLnTau) - b.mean(kLnR1),
                                   b.cov(kLnTau, kLnTau) + b.cov(kLnR1, kLnR1) - 2.0 * b.cov(kLnTau, kLnR1));
  const auto [q, q_s] = from_log(b.mean(kLnQ), b.cov(kLnQ, kLnQ));
  ConvergenceSample row{t, {b.mean(kSoc)}, {std::sqrt(b.cov(kSoc, kSoc))}};
  if (parameters) {
    row.estimate.insert(row.estimate.end(), {r0, r1, c1, q});
    row.sigma.insert(row.sigma.end(), {r0_s, r1_s, c1_s, q_s});
  }
  out.history.push_back(std::move(row));
}

std::string method_name(const BatteryEstimationOptions& o) {
  switch (o.method) {
    case BatteryMethod::CoulombCounting:
      return "coulomb_counting";
    case BatteryMethod::Ekf:
      return o.adaptive_noise ? "adaptive_ekf" : "ekf";
    case BatteryMethod::Ukf:
      return o.adaptive_noise ? "adaptive_ukf" : "ukf";
  }
  return "";
}

// One pass over the samples with either filter (the model is per step: the held current).
template <class Filter>
Identification run(Filter filter, std::span<const BatterySample> samples, const TheveninPrior& prior,
                   const BatteryEstimationOptions& options, std::size_t* skipped) {
  const auto start = std::chrono::steady_clock::now();
  const bool coulomb = options.method == BatteryMethod::CoulombCounting;
  Identification out;
  out.model = "battery";
  out.method = method_name(options);
  out.parameters.push_back({"SOC", "", 0.0, 0.0, {}});
  if (!coulomb) {
    out.parameters.push_back({"R0", "ohm", 0.0, 0.0, {}});
    out.parameters.push_back({"R1", "ohm", 0.0, 0.0, {}});
    out.parameters.push_back({"C1", "F", 0.0, 0.0, {}});
    out.parameters.push_back({"capacity", "Ah", 0.0, 0.0, {}});
  }

  Gaussian<SocState> b;
  b.mean << prior.soc, 0.0, std::log(prior.r0_ohm.median), std::log(prior.r1_ohm.median),
      std::log(prior.tau1_s.median), std::log(prior.capacity_ah.median);
  const auto sq = [](double v) { return v * v; };
  b.cov = (Vec<6>() << sq(prior.soc_sigma), sq(prior.v1_sigma_v), sq(prior.r0_ohm.log_sigma),
           sq(prior.r1_ohm.log_sigma), sq(prior.tau1_s.log_sigma), sq(prior.capacity_ah.log_sigma))
              .finished()
              .asDiagonal();
  SageHusaNoise<1> adaptive(options.sage_husa_forgetting);

  // The history's rows: the belief at each, filtered, or smoothed once the pass is over (then
  // `step` indexes the smoother's record).
  struct Row {
    double t_s;
    std::size_t step;
    Gaussian<SocState> belief;
  };
  std::vector<Row> rows;
  RtsSmoother<SocState> smoother;

  std::size_t bad = 0, k = 0;  // k: the usable samples so far (the smoother's steps)
  double previous_t = -std::numeric_limits<double>::infinity(), previous_i = 0.0, next_history = 0.0,
         t0 = 0.0;
  bool first = true;
  for (const BatterySample& s : samples) {
    if (!usable(s, previous_t)) {
      ++bad;
      continue;
    }
    if (first) next_history = t0 = s.t_s;
    // What the smoother needs of this step: the prediction and cov(x_k, x_k+1). A failed
    // predict leaves the belief as it was: x_k+1 = x_k, their covariance P_k.
    Gaussian<SocState> predicted = b;
    CovOf<SocState> C_prev_next = b.cov;
    if (!first) {
      Filter step = filter;
      // The current between two samples: their mean (trapezoid), with an error of the
      // noise of the mean and of how much it moved (a ramp's deviation from its mean, ΔI/√12).
      step.model.current_a = 0.5 * (previous_i + s.current_a);
      step.model.current_sigma_a = std::sqrt(0.5 * prior.current_sigma_a * prior.current_sigma_a +
                                             std::pow(s.current_a - previous_i, 2) / 12.0);
      step.model.r1_ohm = std::exp(b.mean(kLnR1));
      step.model.tau1_s = std::exp(b.mean(kLnTau));
      step.model.capacity_ah = std::exp(b.mean(kLnQ));
      if (step.predict(b, s.t_s - previous_t, options.smooth ? &C_prev_next : nullptr) != Status::Accepted)
        ++bad;
      predicted = b;
    }
    if (!coulomb) {
      const TerminalVoltage h{&prior.ocv, prior.cells, s.current_a};
      const double r0 = std::exp(b.mean(kLnR0));
      const double r =
          prior.voltage_sigma_v * prior.voltage_sigma_v + std::pow(r0 * prior.current_sigma_a, 2);
      const Vec<1> z(s.voltage_v);
      const Mat<1, 1> R(r);
      const bool adapt = options.adaptive_noise && s.t_s - t0 >= options.adaptation_delay_s;
      const Status st = adapt ? filter.update(b, h, z, R, adaptive).status : filter.update(b, h, z, R).status;
      if (st != Status::Accepted) ++bad;
    }
    if (options.smooth) {
      // With the adaptive R the filtered belief already holds the R̂ this step used.
      if (first)
        smoother.start(b);
      else
        smoother.add(predicted, C_prev_next, b);
    }
    if (s.t_s >= next_history) {
      rows.push_back({s.t_s, k, b});
      next_history += options.history_period_s;
    }
    first = false;
    ++k;
    previous_t = s.t_s;
    previous_i = s.current_a;
  }
  if (first) throw std::invalid_argument("battery samples: none is usable (finite, increasing in time)");
  if (rows.back().t_s != previous_t) rows.push_back({previous_t, k - 1, b});
  if (options.smooth) {
    std::vector<Gaussian<SocState>> smoothed;
    if (smoother.smooth(smoothed) != Status::Accepted)
      throw std::runtime_error("battery smoother: a predicted covariance is not positive definite");
    for (Row& row : rows) row.belief = smoothed[row.step];
  }
  for (const Row& row : rows) record(row.belief, row.t_s, !coulomb, out);
  const ConvergenceSample& last = out.history.back();
  for (std::size_t i = 0; i < out.parameters.size(); ++i) {
    out.parameters[i].estimate = last.estimate[i];
    out.parameters[i].sigma = last.sigma[i];
  }
  out.cost_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (skipped) *skipped = bad;
  return out;
}

}  // namespace

Identification identify_battery(std::span<const BatterySample> samples, const TheveninPrior& prior,
                                const BatteryEstimationOptions& options, std::size_t* skipped) {
  check(prior);
  if (options.smooth && options.method == BatteryMethod::CoulombCounting)
    throw std::invalid_argument(
        "battery options: smooth: needs the EKF or UKF (coulomb counting has no update)");
  TheveninProcess process;
  process.current_sigma_a = prior.current_sigma_a;
  process.random_walk = prior.parameter_random_walk;
  if (options.method == BatteryMethod::Ukf)
    return run(Ukf<TheveninProcess>(process, MerweScaledSigmaPoints{kUkfAlpha}), samples, prior, options,
               skipped);
  return run(Ekf<TheveninProcess>(process, EkfOptions{options.iterations}), samples, prior, options, skipped);
}

}  // namespace uavkf::sysid
