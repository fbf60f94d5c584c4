#include "compare_command.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "output_dir.hpp"
#include "uavkf/eval/verdict.hpp"

namespace uavkf::app {
namespace {

std::string cell(double v, int precision = 3) {
  if (!std::isfinite(v)) return "n/a";
  return fmt::format("{:.{}g}", v, precision);
}

eval::Verdict verdict(const EstimatorSummary& e, int dof) {
  return eval::consistency_verdict({e.nees, e.nees_inside, e.covariance_failures}, dof);
}

std::string duration(double ns) {
  return ns >= 1e4 ? fmt::format("{:.1f} µs", ns / 1e3) : fmt::format("{:.0f} ns", ns);
}

void print_scenario(std::FILE* out, const ScenarioSummary& s) {
  const ApplicationInfo& app = *s.app;
  const std::string data = !s.spec.tracking_case.empty() ? ", case " + s.spec.tracking_case
                           : !s.spec.identification_source.empty()
                               ? ", config " + s.spec.identification_source
                               : ", flight " + s.spec.flight_source;
  fmt::print(out, "\n== {} ({}, {}{}) ==\n", s.spec.name, s.spec.application, s.spec.condition, data);
  std::size_t w = 9;
  for (const EstimatorSummary& e : s.estimators) w = std::max(w, e.estimator.size());
  fmt::print(out, "{:<{}} {:<19} {:>9} {:>8} {:>7} {:>8} {:>10} {:>8}  {}\n", "estimator", w, "family",
             "RMSE", fmt::format("NEES/{}", app.nees_dof), "in 95%", fmt::format("NIS/{}", app.nis_dof),
             "ns/step", "rejected", "consistency");
  for (const EstimatorSummary& e : s.estimators)
    fmt::print(out, "{:<{}} {:<19} {:>9} {:>8} {:>7} {:>8} {:>10} {:>8}  {}\n", e.estimator, w,
               eval::to_string(e.family), cell(e.rmse), cell(e.nees / app.nees_dof),
               std::isfinite(e.nees_inside) ? fmt::format("{:.0f}%", 100 * e.nees_inside) : "n/a",
               cell(e.nis / app.nis_dof), cell(e.ns_per_step, 4), e.rejected,
               eval::to_string(verdict(e, app.nees_dof)));
  fmt::print(out, "RMSE: {}, over {} seeds.\n", app.rmse_label,
             s.estimators.empty() ? 0 : s.estimators.front().seeds);
  // The application's own figures (by default its means over the runs, the ROC points left
  // to the report), in columns as wide as their headers (the default's at 22).
  // An application's own list leaves out the columns no row has a figure in.
  std::vector<std::pair<std::string, std::string>> figures;
  for (const auto& column : app.table_extras)
    if (std::any_of(s.estimators.begin(), s.estimators.end(), [&](const EstimatorSummary& e) {
          const auto v = e.extra.find(column.first);
          return v != e.extra.end() && std::isfinite(v->second);
        }))
      figures.push_back(column);
  if (app.table_extras.empty())
    for (const std::string& k : app.mean_extras)
      if (!k.starts_with("roc_")) figures.emplace_back(k, k);
  const auto width = [&](const std::string& header) {
    return std::max<std::size_t>(app.table_extras.empty() ? 22 : 8, header.size());
  };
  if (!figures.empty()) {
    fmt::print(out, "{:<{}}", "", w);
    for (const auto& [key, header] : figures) fmt::print(out, " {:>{}}", header, width(header));
    fmt::print(out, "\n");
    for (const EstimatorSummary& e : s.estimators) {
      fmt::print(out, "{:<{}}", e.estimator, w);
      for (const auto& [key, header] : figures) {
        const auto v = e.extra.find(key);
        fmt::print(out, " {:>{}}", v == e.extra.end() ? "n/a" : cell(v->second), width(header));
      }
      fmt::print(out, "\n");
    }
  }

  // In words. The smoothers and batch fits use every measurement of the run, so the filters
  // are ranked without them; the best of those is named after.
  std::vector<const EstimatorSummary*> by_rmse, smoothers;
  for (const EstimatorSummary& e : s.estimators)
    if (std::isfinite(e.rmse))
      (e.family == eval::EstimatorFamily::Smoother || e.family == eval::EstimatorFamily::Batch ? smoothers
                                                                                               : by_rmse)
          .push_back(&e);
  if (by_rmse.empty()) return;
  // Detectors rank by their misses first: a test that finds one fault in thirty fast is not
  // the best.
  const auto missed = [](const EstimatorSummary* e) {
    const auto m = e->extra.find("missed_detection_rate");
    return m == e->extra.end() || !std::isfinite(m->second) ? 0.0 : m->second;
  };
  std::sort(by_rmse.begin(), by_rmse.end(),
            [&](auto* a, auto* b) { return std::pair(missed(a), a->rmse) < std::pair(missed(b), b->rmse); });
  const EstimatorSummary& best = *by_rmse.front();
  const EstimatorSummary& worst = *by_rmse.back();
  std::string words = fmt::format("Most accurate: {} ({})", best.estimator, cell(best.rmse));
  if (by_rmse.size() > 1)
    words +=
        fmt::format("; least: {} ({}, {:.1f}x)", worst.estimator, cell(worst.rmse), worst.rmse / best.rmse);
  if (!smoothers.empty()) {
    const EstimatorSummary& smoothed = **std::min_element(smoothers.begin(), smoothers.end(),
                                                          [](auto* a, auto* b) { return a->rmse < b->rmse; });
    words += fmt::format(" (over the whole run at once: {} {})", smoothed.estimator, cell(smoothed.rmse));
  }
  std::vector<std::string> consistent, over;
  for (const EstimatorSummary& e : s.estimators) {
    const eval::Verdict v = verdict(e, app.nees_dof);
    if (v == eval::Verdict::Consistent) consistent.push_back(e.estimator);
    if (v == eval::Verdict::Overconfident) over.push_back(e.estimator);
  }
  // Rows without a covariance (detectors, controllers) have no consistency to speak of.
  const bool any_covariance = std::any_of(
      s.estimators.begin(), s.estimators.end(),
      [&](const EstimatorSummary& e) { return verdict(e, app.nees_dof) != eval::Verdict::NoCovariance; });
  if (any_covariance)
    words += fmt::format(". Consistent: {}",
                         consistent.empty() ? "none" : fmt::format("{}", fmt::join(consistent, ", ")));
  if (!over.empty()) words += fmt::format("; overconfident: {}", fmt::join(over, ", "));
  // What the robust or adaptive filters buy against the plain one of their family.
  const auto plain = std::find_if(s.estimators.begin(), s.estimators.end(),
                                  [](const EstimatorSummary& e) { return eval::is_plain(e.family); });
  if (plain != s.estimators.end() && best.estimator != plain->estimator && std::isfinite(plain->rmse))
    words += fmt::format(". Against {}: {} has {:.0f}% of its error", plain->estimator, best.estimator,
                         100.0 * best.rmse / plain->rmse);
  const auto cheapest = std::min_element(s.estimators.begin(), s.estimators.end(),
                                         [](auto& a, auto& b) { return a.ns_per_step < b.ns_per_step; });
  const auto dearest = std::max_element(s.estimators.begin(), s.estimators.end(),
                                        [](auto& a, auto& b) { return a.ns_per_step < b.ns_per_step; });
  words += fmt::format(". Cheapest: {} ({}/step), dearest: {} ({}/step, {:.1f}x).", cheapest->estimator,
                       duration(cheapest->ns_per_step), dearest->estimator, duration(dearest->ns_per_step),
                       dearest->ns_per_step / cheapest->ns_per_step);
  fmt::print(out, "{}\n", words);
}

}  // namespace

void print_comparison(std::FILE* out, const CampaignResult& result) {
  fmt::print(out, "Suite '{}': {} runs made, {} reused from an earlier run of the campaign.\n", result.suite,
             result.runs_done, result.runs_reused);
  for (const ScenarioSummary& s : result.scenarios) print_scenario(out, s);
  fmt::print(
      out,
      "\nNEES/n and NIS/m: the means over their dimensions (1 for a consistent filter); in 95%: the steps "
      "whose NEES lies inside chi2(n)'s 95% interval (95% if consistent; 'consistent' from {:.0f}% with "
      "NEES/n within [{:.2f}, {:.2f}]). ns/step: wall time of the estimator's loop while the campaign ran "
      "(for clean figures: `make bench`).\n",
      100 * eval::kConsistentInside, eval::kPessimisticRatio, eval::kOverconfidentRatio);
}

void compare_command(const CompareOptions& options) {
  const Suite suite = load_suite(options.suite);
  check_output_dir(options.campaign.output_dir);
  const CampaignResult result = run_campaign(suite, options.campaign);
  print_comparison(stdout, result);
  fmt::print(
      "\nResults in {} (results.json, results.csv, runs.csv, runs/, traces/); `uavkf report {}` draws "
      "them.\n",
      options.campaign.output_dir.string(), options.campaign.output_dir.string());
}

}  // namespace uavkf::app
