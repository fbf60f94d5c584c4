#pragma once
// The residual tests of fdi/ on an INS replay's innovations (InsReplayOptions::
// record_innovations): one monitor source per channel that had updates, at the channel's
// mean rate over the replay, its detections in time order. What `uavkf replay --fdi` lists
// and the fdi campaign scores.
#include <span>
#include <vector>

#include "uavkf/fdi/residual_monitor.hpp"
#include "uavkf/nav/ins_replay.hpp"

namespace uavkf::app {

/// The monitor set up for a replay's channels (the tests' thresholds), then run over its
/// innovations in time order: two steps, so that a benchmark times the second alone.
class InsResidualTests {
 public:
  /// Throws std::invalid_argument when the replay kept no innovations.
  InsResidualTests(const nav::InsReplayResult& replay, const fdi::ResidualTestOptions& options);
  void run();
  const fdi::ResidualMonitor& monitor() const { return monitor_; }

 private:
  struct Update {
    double t_s;
    std::size_t source;
    std::span<const double> rows;
  };
  fdi::ResidualMonitor monitor_;
  std::vector<Update> updates_;
};

/// Both steps at once.
fdi::ResidualMonitor test_ins_residuals(const nav::InsReplayResult& replay, const fdi::ResidualTestOptions& options);

}  // namespace uavkf::app
