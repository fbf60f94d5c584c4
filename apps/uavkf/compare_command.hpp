#pragma once
// `uavkf compare SUITE.toml [-o DIR] [--threads N]`: runs (or resumes) a comparison campaign
// and prints, per scenario, the table and the comparison the survey makes in words — which
// estimator is most accurate, which are consistent, how much a robust or adaptive filter buys
// under its condition, and what each costs. `uavkf report DIR` draws it.
#include <cstdio>
#include <filesystem>

#include "campaign.hpp"

namespace uavkf::app {

struct CompareOptions {
  std::filesystem::path suite;
  CampaignOptions campaign;
};

void compare_command(const CompareOptions& options);

/// The tables and the verdicts of a finished campaign.
void print_comparison(std::FILE* out, const CampaignResult& result);

}  // namespace uavkf::app
