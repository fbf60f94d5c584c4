#include "report_command.hpp"

#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace uavkf::app {
namespace fs = std::filesystem;
namespace {

// Where the uavkf Python package is, tried in order.
fs::path python_package_dir() {
  if (const char* dir = std::getenv("UAVKF_PYTHONPATH")) return dir;
  const fs::path exe_dir = fs::read_symlink("/proc/self/exe").parent_path();
  for (const fs::path& candidate : {exe_dir / ".." / "python", exe_dir / ".." / UAVKF_PYTHON_INSTALL_SUBDIR})
    if (fs::exists(candidate / "uavkf" / "report.py")) return fs::weakly_canonical(candidate);
  throw std::runtime_error("report: the uavkf Python package is not beside " + exe_dir.string() +
                           " (build the project, or set UAVKF_PYTHONPATH)");
}

}  // namespace

fs::path report_command(const ReportOptions& options) {
  if (!fs::is_regular_file(options.results_dir / "results.json") &&
      !fs::is_regular_file(options.results_dir / "identification.json"))
    throw std::runtime_error(
        options.results_dir.string() +
        ": no results.json or identification.json (run `uavkf compare` or `uavkf identify "
        "-o DIR` first)");
  const fs::path output = options.output.empty() ? options.results_dir / "report.html" : options.output;
  const fs::path package = python_package_dir();

  // The environment with the package first on PYTHONPATH.
  std::vector<std::string> env;
  std::string python_path = "PYTHONPATH=" + package.string();
  for (char** e = environ; *e; ++e) {
    const std::string v = *e;
    if (v.rfind("PYTHONPATH=", 0) == 0) {
      python_path += ":" + v.substr(11);
    } else {
      env.push_back(v);
    }
  }
  env.push_back(python_path);
  env.push_back("MPLBACKEND=Agg");
  std::vector<char*> envp;
  for (std::string& v : env) envp.push_back(v.data());
  envp.push_back(nullptr);

  std::vector<std::string> args = {UAVKF_PYTHON_EXECUTABLE,      "-m", "uavkf.report",
                                   options.results_dir.string(), "-o", output.string()};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), envp.data()) != 0)
    throw std::runtime_error(std::string("report: cannot run ") + UAVKF_PYTHON_EXECUTABLE);
  int status = 0;
  if (waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("report: " + std::string(UAVKF_PYTHON_EXECUTABLE) + " -m uavkf.report failed");
  return output;
}

}  // namespace uavkf::app
