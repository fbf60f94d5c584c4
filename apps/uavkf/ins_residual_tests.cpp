#include "ins_residual_tests.hpp"

#include <algorithm>
#include <stdexcept>
#include <tuple>

namespace uavkf::app {

InsResidualTests::InsResidualTests(const nav::InsReplayResult& replay,
                                   const fdi::ResidualTestOptions& options)
    : monitor_(options) {
  const auto has = [&](auto&& pred) {
    return std::any_of(replay.sensors.begin(), replay.sensors.end(), pred);
  };
  if (has([](const nav::InnovationStats& s) { return s.samples > 0; }) &&
      !has([](const nav::InnovationStats& s) { return !s.series.empty(); }))
    throw std::invalid_argument("residual tests: the replay kept no innovations (record_innovations)");
  for (const nav::InnovationStats& s : replay.sensors) {
    if (s.series.size() < 2 || !(s.series.back().t_s > s.series.front().t_s)) continue;
    const double rate_hz =
        static_cast<double>(s.series.size() - 1) / (s.series.back().t_s - s.series.front().t_s);
    const std::size_t source = monitor_.add_source(s.sensor, s.rows, rate_hz);
    for (const nav::NormalisedInnovation& n : s.series)
      updates_.push_back(
          {n.t_s, source, std::span<const double>(n.rows.data(), static_cast<std::size_t>(s.rows))});
  }
  // In time order across the sources, as the filter made them (stable: each source's own
  // order is kept).
  std::stable_sort(updates_.begin(), updates_.end(),
                   [](const Update& a, const Update& b) { return a.t_s < b.t_s; });
}

void InsResidualTests::run() {
  for (const Update& u : updates_) std::ignore = monitor_.add(u.source, u.t_s, u.rows);
}

fdi::ResidualMonitor test_ins_residuals(const nav::InsReplayResult& replay,
                                        const fdi::ResidualTestOptions& options) {
  InsResidualTests tests(replay, options);
  tests.run();
  return tests.monitor();
}

}  // namespace uavkf::app
