#pragma once
// A numeric CSV file read whole (the PX4 replay set's and the thrust stand's readers): a fixed
// header line, every field a finite number, each row with the line it came from; errors as
// FormatError "FILE:LINE: reason". The file is checked and read as input_file.hpp says (a
// regular file, lines of at most kMaxLineBytes, quoted input cut to kEchoBytes). Private to
// the readers (not installed).
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "uavkf/io/error.hpp"

namespace uavkf::io {

struct CsvTable {
  std::string file;
  std::size_t columns = 0;
  std::vector<double> values;  ///< row-major
  std::vector<std::size_t> lines;
  std::string comment;  ///< the '#' line before the header, if asked for

  std::size_t size() const { return lines.size(); }
  const double* row(std::size_t k) const { return &values[k * columns]; }
  [[noreturn]] void fail(std::size_t line, const std::string& why) const {
    throw FormatError(file + ":" + std::to_string(line) + ": " + why);
  }
};

struct CsvOptions {
  bool comment_line = false;             ///< a '#' line comes before the header
  bool increasing_first_column = false;  ///< the first column is a time that must not go back
};

CsvTable read_csv_table(const std::filesystem::path& path, std::string_view header, CsvOptions options);

std::vector<std::string_view> split_csv_fields(std::string_view line);
/// A whole field in strtod's syntax in the C locale, no spaces around it: decimal or
/// hexadecimal ("0x1.8p3"), an optional '+' or '-', "inf", "infinity", "nan" (any case). False
/// for anything else (and for a value out of double's range).
bool parse_strtod_form(std::string_view s, double& x);
/// parse_strtod_form and finite.
bool parse_csv_number(std::string_view s, double& x);

}  // namespace uavkf::io
