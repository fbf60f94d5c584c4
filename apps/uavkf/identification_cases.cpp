#include "identification_cases.hpp"

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include "scenario/identification_run.hpp"

namespace uavkf::app {
namespace {

using eval::EstimatorFamily;

struct MethodName {
  std::string estimator, method;
  EstimatorFamily family;
};

// Every method of every model (a scenario runs those its model has).
const std::vector<MethodName>& method_names() {
  static const std::vector<MethodName> names = {
      {"coulomb counting", "coulomb_counting", EstimatorFamily::Kf},
      {"EKF", "ekf", EstimatorFamily::Ekf},
      {"IEKF", "iekf", EstimatorFamily::Ekf},
      {"UKF", "ukf", EstimatorFamily::Ukf},
      {"adaptive EKF", "adaptive_ekf", EstimatorFamily::Adaptive},
      {"adaptive UKF", "adaptive_ukf", EstimatorFamily::AdaptiveUkf},
      {"output error", "output_error", EstimatorFamily::Batch},
      {"RLS", "rls", EstimatorFamily::Kf},  // equation error: the KF of a linear-in-parameters model
  };
  return names;
}

RunOutput identification_run(const std::string& method, const ScenarioSpec& spec, std::uint64_t seed,
                             bool with_trace) {
  const scenario::IdentificationConfig config = scenario::with_method(
      scenario::parse_identification_config(spec.identification_text, spec.identification_source,
                                            spec.identification_dir),
      method);
  const scenario::IdentificationRun r = scenario::run_identification(config, seed);
  RunOutput out;
  RunMetrics& m = out.metrics;
  double sum_e2 = 0.0, sum_z2 = 0.0;
  int inside = 0;
  for (const sysid::IdentifiedParameter& p : r.id.parameters) {
    const double e = sysid::relative_error(p), z = sysid::normalised_error(p);
    sum_e2 += e * e;
    sum_z2 += z * z;
    inside += std::abs(z) <= 1.959964;
    m.extra[p.name + " error (%)"] = 100.0 * e;
  }
  const double n = static_cast<double>(r.id.parameters.size());
  m.rmse = 100.0 * std::sqrt(sum_e2 / n);
  m.nees = sum_z2 / n;
  m.nees_inside = inside / n;
  m.steps = static_cast<int>(r.samples);
  m.rejected = static_cast<int>(r.skipped);
  m.ns_per_step = r.samples ? 1e9 * r.id.cost_s / static_cast<double>(r.samples) : NAN;
  if (const auto soc = r.figures.find("soc_error"); soc != r.figures.end())
    m.extra["SOC error (%)"] = 100.0 * soc->second;
  if (!with_trace) return out;
  Trace& t = out.trace.emplace();
  for (const sysid::IdentifiedParameter& p : r.id.parameters)
    t.components.push_back(p.unit.empty() ? p.name : p.name + " (" + p.unit + ")");
  const std::size_t k = r.id.parameters.size();
  t.truth.resize(k);
  t.estimate.resize(k);
  t.sigma.resize(k);
  for (const sysid::ConvergenceSample& h : r.id.history) {
    t.t_s.push_back(h.t_s);
    double z2 = 0.0;
    for (std::size_t i = 0; i < k; ++i) {
      const double truth = *r.id.parameters[i].truth;
      t.truth[i].push_back(truth);
      t.estimate[i].push_back(h.estimate[i]);
      t.sigma[i].push_back(h.sigma[i]);
      const double z = (h.estimate[i] - truth) / h.sigma[i];
      z2 += z * z;
    }
    t.nees.push_back(z2 / static_cast<double>(k));
    t.nis.push_back(NAN);
  }
  return out;
}

}  // namespace

std::vector<EstimatorInfo> identification_estimators() {
  std::vector<EstimatorInfo> out;
  for (const MethodName& n : method_names())
    out.push_back({n.estimator, n.family,
                   [method = n.method](const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
                     return identification_run(method, spec, seed, with_trace);
                   }});
  return out;
}

const std::string& identification_method(const std::string& estimator) {
  for (const MethodName& n : method_names())
    if (n.estimator == estimator) return n.method;
  throw std::invalid_argument("no identification estimator '" + estimator + "'");
}

}  // namespace uavkf::app
