#pragma once
// The residual tests of fdi/ on an INS replay's innovations (InsReplayOptions::
// record_innovations): one monitor source per channel that had updates, at the channel's
// mean rate over the replay, its detections in time order. What `uavkf replay --fdi` lists
// and the fdi campaign scores.
#include "uavkf/fdi/residual_monitor.hpp"
#include "uavkf/nav/ins_replay.hpp"

namespace uavkf::app {

/// Throws std::invalid_argument when the replay kept no innovations.
fdi::ResidualMonitor test_ins_residuals(const nav::InsReplayResult& replay, const fdi::ResidualTestOptions& options);

}  // namespace uavkf::app
