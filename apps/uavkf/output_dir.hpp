#pragma once
// An output folder checked before any work: refused (with the reason) when it is an empty
// name, exists as something other than a folder, or cannot be created or written; nothing is
// created here, so a refused command leaves no half-written folder behind.
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace uavkf::app {

inline void check_output_dir(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  if (dir.empty()) throw std::invalid_argument("the output folder is an empty name");
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      throw std::invalid_argument(dir.string() + ": exists and is not a folder (the output folder)");
    if (::access(dir.c_str(), W_OK | X_OK) != 0)
      throw std::invalid_argument(dir.string() + ": the output folder is not writable");
    return;
  }
  // Created later with its missing parents: the nearest existing ancestor must take them.
  fs::path parent = fs::absolute(dir, ec).parent_path();
  while (!parent.empty() && !fs::exists(parent, ec) && parent != parent.root_path())
    parent = parent.parent_path();
  if (!fs::is_directory(parent, ec) || ::access(parent.c_str(), W_OK | X_OK) != 0)
    throw std::invalid_argument(dir.string() + ": the output folder cannot be created (" + parent.string() +
                                " is not a writable folder)");
}

}  // namespace uavkf::app
