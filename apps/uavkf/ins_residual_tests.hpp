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
/// innovations in time order: two steps, so that a campaign times the second alone. It reads
/// the replay's innovations in place: the replay must outlive it.
class InsResidualTests {
 public:
  /// Throws std::invalid_argument when the replay kept no innovations, or a channel's rate is
  /// one no test can be set for at the options' false-alarm rate (the message names it).
  InsResidualTests(const nav::InsReplayResult& replay, const fdi::ResidualTestOptions& options);
  InsResidualTests(nav::InsReplayResult&&, const fdi::ResidualTestOptions&) = delete;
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
fdi::ResidualMonitor test_ins_residuals(const nav::InsReplayResult& replay,
                                        const fdi::ResidualTestOptions& options);

}  // namespace uavkf::app
