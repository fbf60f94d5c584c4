#pragma once
// The one error type of the readers and writers: unreadable or malformed files.
#include <stdexcept>

namespace uavkf::io {

/// Thrown for unreadable or malformed files; what() names the file and where in it (line,
/// byte offset, dataset or field) and the reason: "FILE:LINE: reason".
class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace uavkf::io
