#include "uavkf/io/input_file.hpp"

#include <cerrno>
#include <system_error>

namespace uavkf::io {
namespace {

namespace fs = std::filesystem;

std::string file_kind(fs::file_type type) {
  switch (type) {
    case fs::file_type::directory:
      return "a directory";
    case fs::file_type::fifo:
      return "a FIFO";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::socket:
      return "a socket";
    default:
      return "of an unknown type";
  }
}

// ", a symbolic link to TARGET" when `path` is a link (its final target, or the first link's
// text when that does not resolve).
std::string symlink_note(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_symlink(fs::symlink_status(path, ec))) return "";
  fs::path target = fs::canonical(path, ec);
  if (ec) target = fs::read_symlink(path, ec);
  return ", a symbolic link to " + target.string();
}

std::string errno_text(int err) { return err ? std::generic_category().message(err) : "unknown reason"; }

}  // namespace

bool path_exists(const fs::path& path) noexcept {
  std::error_code ec;
  return fs::exists(fs::symlink_status(path, ec));
}

std::uintmax_t check_regular_file(const fs::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  const fs::file_status s = fs::status(path, ec);  // follows links; opens nothing
  if (s.type() == fs::file_type::not_found) {
    const std::string note = symlink_note(path);
    throw FormatError(name + ": no such file" + (note.empty() ? "" : " (" + note.substr(2) + ")"));
  }
  if (ec) throw FormatError(name + ": cannot be read (" + ec.message() + ")");
  if (s.type() != fs::file_type::regular)
    throw FormatError(name + ": not a regular file (" + file_kind(s.type()) + symlink_note(path) + ")");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw FormatError(name + ": cannot be read (" + ec.message() + ")");
  return size;
}

std::ifstream open_regular_file(const fs::path& path) {
  check_regular_file(path);
  errno = 0;
  std::ifstream in(path, std::ios::in | std::ios::binary);
  if (!in) throw FormatError(path.string() + ": cannot be read (" + errno_text(errno) + ")");
  return in;
}

std::string read_text_file(const fs::path& path, std::uintmax_t max_bytes) {
  std::ifstream in = open_regular_file(path);
  std::string text;
  char chunk[64 * 1024];
  while (in) {
    in.read(chunk, sizeof chunk);
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_bytes)
      throw FormatError(path.string() + ": more than " + std::to_string(max_bytes) +
                        " bytes (the limit of a file read whole)");
  }
  if (in.bad()) throw FormatError(path.string() + ": read failed");
  return text;
}

std::string quoted_excerpt(std::string_view text, std::size_t max_bytes) {
  if (text.size() <= max_bytes) return "'" + std::string(text) + "'";
  std::size_t cut = max_bytes;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // a continuation byte
  return "'" + std::string(text.substr(0, cut)) + "…' (" + std::to_string(text.size()) + " bytes)";
}

LineReader::LineReader(const fs::path& path, std::size_t max_line_bytes)
    : file_(path.string()), in_(open_regular_file(path)), buffer_(max_line_bytes + 2) {}

void LineReader::fail(std::size_t line, const std::string& why) const {
  throw FormatError(file_ + ":" + std::to_string(line) + ": " + why);
}

bool LineReader::next(std::string& line) {
  // getline stores at most buffer_.size() - 1 = max + 1 characters: one more than a line may have.
  const auto size = static_cast<std::streamsize>(buffer_.size());
  in_.getline(buffer_.data(), size);
  const std::streamsize got = in_.gcount();
  if (in_.bad()) fail(line_ + 1, "read failed");
  if (got == 0 && in_.fail()) return false;  // the end of the file
  ++line_;
  // Without failbit or eofbit the newline was extracted too (counted, not stored).
  const bool newline = !in_.fail() && !in_.eof();
  std::size_t stored = static_cast<std::size_t>(got) - (newline ? 1 : 0);
  if (in_.fail() || stored > buffer_.size() - 2)
    fail(line_, "line longer than " + std::to_string(buffer_.size() - 2) + " bytes");
  if (stored > 0 && buffer_[stored - 1] == '\r') --stored;
  line.assign(buffer_.data(), stored);
  return true;
}

}  // namespace uavkf::io
