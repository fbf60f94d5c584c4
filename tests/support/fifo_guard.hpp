#pragma once
// For the tests that hand a reader a FIFO, which it must refuse before opening: were it to open
// it, open(2) would block until a writer came. The guard is that writer, late: if the test has
// not finished within 2 s, it opens the FIFO for writing and closes it, so a wrongly blocked
// reader sees an empty file and the test fails instead of hanging.
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace uavkf::test_support {

class FifoGuard {
 public:
  /// Makes the FIFO `path` (mkfifo) and watches it.
  explicit FifoGuard(const std::filesystem::path& path) : path_(path) {
    created_ = ::mkfifo(path.c_str(), 0600) == 0;
    thread_ = std::thread([this] {
      std::unique_lock lock(mutex_);
      if (cv_.wait_for(lock, std::chrono::seconds(2), [this] { return done_; })) return;
      for (int i = 0; i < 200 && !done_; ++i) {  // a non-blocking open for writing needs a reader
        const int fd = ::open(path_.c_str(), O_WRONLY | O_NONBLOCK);
        if (fd >= 0) {
          ::close(fd);
          return;
        }
        cv_.wait_for(lock, std::chrono::milliseconds(10), [this] { return done_; });
      }
    });
  }
  ~FifoGuard() {
    {
      const std::lock_guard lock(mutex_);
      done_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  FifoGuard(const FifoGuard&) = delete;
  FifoGuard& operator=(const FifoGuard&) = delete;

  bool created() const { return created_; }

 private:
  std::filesystem::path path_;
  bool created_ = false;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace uavkf::test_support
