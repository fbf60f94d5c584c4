#pragma once
// What the fuzz targets share: the input as bytes or text, written where a reader that takes a
// path can read it (a folder per process under the temporary directory, emptied per input),
// and a CSV set packed in one input as sections "--- NAME\n...", so that one mutated input
// can change any file of the set and which files are present. Anything a reader throws that
// is not its documented error type escapes LLVMFuzzerTestOneInput: std::terminate, which
// libFuzzer reports as a crash with the input saved.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>
#include <string_view>

namespace uavkf::fuzz {

inline std::string_view text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// This process's scratch folder, emptied: each input starts from nothing.
inline std::filesystem::path fresh_dir() {
  static const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("uavkf-fuzz-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void write_file(const std::filesystem::path& file, std::string_view bytes) {
  std::ofstream(file, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// Splits "--- NAME\n<contents>--- NAME2\n..." into files of `dir`; a NAME outside `names` is
/// skipped (the mutator cannot write elsewhere). Text before the first section is ignored.
inline void write_sections(std::string_view input, const std::filesystem::path& dir,
                           std::initializer_list<std::string_view> names) {
  constexpr std::string_view kMark = "--- ";
  std::size_t at = input.starts_with(kMark) ? 0 : input.find("\n" + std::string(kMark));
  while (at != std::string_view::npos) {
    if (input[at] == '\n') ++at;
    const std::size_t name_end = input.find('\n', at);
    if (name_end == std::string_view::npos) return;
    const std::string_view name = input.substr(at + kMark.size(), name_end - at - kMark.size());
    const std::size_t next = input.find("\n" + std::string(kMark), name_end);
    const std::size_t end = next == std::string_view::npos ? input.size() : next + 1;
    for (std::string_view allowed : names)
      if (name == allowed)
        write_file(dir / std::string(name), input.substr(name_end + 1, end - name_end - 1));
    at = next;
  }
}

}  // namespace uavkf::fuzz
