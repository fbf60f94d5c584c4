#pragma once
// Machine-readable output of `uavkf demo --json`:
//   {"cases": [{"name", "runs", "steps", "results": [{"filter", "rmse", "nees", "nis",
//                                                      "ns_per_step", "rejected"}, ...]}, ...]}
// Keys keep this order (ordered_json); a non-finite score is written as null.
#include <vector>

#include <nlohmann/json.hpp>

#include "results.hpp"

namespace uavkf::app {

nlohmann::ordered_json to_json(const std::vector<CaseResult>& cases);

}  // namespace uavkf::app
