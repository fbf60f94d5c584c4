#pragma once
// What a Monte Carlo case reports: one row of scores per filter.
#include <string>
#include <vector>

namespace uavkf::app {

struct FilterResult {
  std::string filter;
  double rmse;         ///< position RMSE over all runs and steps, m
  double nees;         ///< mean NEES of the full state (a consistent filter gives the state dim)
  double nis;          ///< mean NIS (a consistent filter gives the measurement dim)
  double ns_per_step;  ///< wall time of predict + update per step, ns
  int rejected;        ///< steps whose predict or update was not accepted
};

struct CaseResult {
  std::string name;
  int runs;
  int steps;
  int state_dim;        ///< expected mean NEES
  int measurement_dim;  ///< expected mean NIS
  std::vector<FilterResult> results;
};

}  // namespace uavkf::app
