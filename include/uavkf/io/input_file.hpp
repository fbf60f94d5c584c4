#pragma once
// Opening input files safely. Every reader of a file named by a user (the flight-log, PX4
// replay and thrust-stand CSVs, BROAD's HDF5, the scenario, identification and suite TOMLs,
// the attitude bench's published results) checks the file with check_regular_file before
// opening it: opening a FIFO for reading blocks until a writer comes, a device such as
// /dev/zero never ends, a directory reads as nothing. Symbolic links are followed: a link to a
// regular file is that file, a link to /dev/zero is a device.
//
// The limits, and why:
//   kMaxLineBytes      64 KiB, one line of a CSV format: their real lines are under 1 KiB (the
//                      widest, truth.csv, 21 numbers of at most 24 characters); a longer line
//                      is refused by its number after reading at most this much of it.
//   kMaxTextFileBytes  8 MiB, a file read whole (TOML and JSON configs): the shipped ones are
//                      under 25 KiB (BROAD's published results 22 KiB, scenarios a few KiB).
//   kEchoBytes         60, input text quoted in an error message; longer text is cut there (at
//                      a UTF-8 character boundary) and its length given.
// The check and the open are two steps: a file replaced by a FIFO between them is not caught.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "uavkf/io/error.hpp"

namespace uavkf::io {

inline constexpr std::size_t kMaxLineBytes = 64 * 1024;
inline constexpr std::uintmax_t kMaxTextFileBytes = 8 * 1024 * 1024;
inline constexpr std::size_t kEchoBytes = 60;

/// Whether anything has the name `path`, a dangling symbolic link too (never throws): an
/// optional file of a directory format is absent only when nothing has its name.
bool path_exists(const std::filesystem::path& path) noexcept;

/// Checks, without opening it, that `path` (links followed) is a regular file, and returns its
/// size in bytes. Throws FormatError "PATH: no such file", "PATH: not a regular file (a
/// directory)" (a FIFO, a character device, a block device, a socket; through a symbolic link
/// the message names its target) or "PATH: cannot be read (REASON)".
std::uintmax_t check_regular_file(const std::filesystem::path& path);

/// check_regular_file, then the file opened for reading in binary mode; FormatError "PATH:
/// cannot be read (REASON)" when the open fails.
std::ifstream open_regular_file(const std::filesystem::path& path);

/// The whole of a regular file, for the readers that parse a file at once (TOML, JSON).
/// FormatError as open_regular_file, or "PATH: more than M bytes (the limit of a file read
/// whole)" for a file over `max_bytes` (checked as it is read: a file may grow, /proc's have
/// size 0).
std::string read_text_file(const std::filesystem::path& path, std::uintmax_t max_bytes = kMaxTextFileBytes);

/// `text` in single quotes for an error message; text over `max_bytes` is cut at a character
/// boundary and marked: 'abc…' (50000000 bytes).
std::string quoted_excerpt(std::string_view text, std::size_t max_bytes = kEchoBytes);

/// A text file line by line through a bounded buffer (std::getline would hold a 4 GB line
/// without a newline whole): FormatError "FILE:LINE: line longer than N bytes" as soon as a
/// line exceeds `max_line_bytes`, "FILE:LINE: read failed" on an I/O error.
class LineReader {
 public:
  /// Opens `path` with open_regular_file.
  explicit LineReader(const std::filesystem::path& path, std::size_t max_line_bytes = kMaxLineBytes);

  /// The next line, without its "\n" or "\r\n"; false at the end of the file.
  bool next(std::string& line);
  /// The number of the line `next` returned last (1-based; 0 before the first).
  std::size_t line_number() const { return line_; }
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(std::size_t line, const std::string& why) const;

 private:
  std::string file_;
  std::ifstream in_;
  std::vector<char> buffer_;
  std::size_t line_ = 0;
};

}  // namespace uavkf::io
