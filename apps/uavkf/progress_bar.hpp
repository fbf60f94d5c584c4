#pragma once
// A progress bar on stderr for jobs done by a pool of threads (a campaign's runs, an
// identification's Monte Carlo flights): "[#####     ] 12/40 what", drawn only on a terminal.
#include <mutex>
#include <string>

#include <fmt/format.h>
#include <unistd.h>

namespace uavkf::app {

class ProgressBar {
 public:
  ProgressBar(int total, bool enabled) : total_(total), enabled_(enabled && ::isatty(STDERR_FILENO)) {}
  /// One job done; thread-safe.
  void tick(const std::string& what) {
    const std::lock_guard lock(mutex_);
    ++done_;
    if (!enabled_) return;
    constexpr int kWidth = 30;
    const int filled = total_ ? kWidth * done_ / total_ : kWidth;
    fmt::print(stderr, "\r[{:<{}}] {}/{} {:<40.40}", std::string(filled, '#'), kWidth, done_, total_, what);
    if (done_ == total_) fmt::print(stderr, "\n");
  }

 private:
  int total_, done_ = 0;
  bool enabled_;
  std::mutex mutex_;
};

}  // namespace uavkf::app
