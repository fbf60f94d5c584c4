#pragma once
// `uavkf report DIR [-o FILE]`: the self-contained HTML report of a comparison campaign, or
// the convergence page of one identification (`uavkf identify CONFIG -o DIR`)
// (plots by matplotlib, through the Python package's uavkf.report). The command finds the
// package beside the tool — build/python in a build tree, the installed site-packages
// folder in an install tree — or in $UAVKF_PYTHONPATH, and runs it with the interpreter the
// build was configured for (Debian's /usr/bin/python3).
#include <filesystem>

namespace uavkf::app {

struct ReportOptions {
  std::filesystem::path results_dir;
  std::filesystem::path output;  ///< empty: DIR/report.html
};

/// Returns the report's path; throws std::runtime_error when Python fails (its message on stderr).
std::filesystem::path report_command(const ReportOptions& options);

}  // namespace uavkf::app
