#include "csv_table.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

#include "uavkf/io/input_file.hpp"

namespace uavkf::io {

std::vector<std::string_view> split_csv_fields(std::string_view line) {
  std::vector<std::string_view> fields;
  for (std::size_t start = 0;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma - start));
    if (comma == std::string_view::npos) return fields;
    start = comma + 1;
  }
}

bool parse_strtod_form(std::string_view s, double& x) {
  // std::from_chars is strtod in the C locale but for a leading '+' and the "0x" prefix.
  const bool negative = s.starts_with('-');
  if (negative || s.starts_with('+')) s.remove_prefix(1);
  std::chars_format format = std::chars_format::general;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    s.remove_prefix(2);
    if (!std::isxdigit(static_cast<unsigned char>(s[0])) && s[0] != '.') return false;  // not "0x-1", "0xinf"
    format = std::chars_format::hex;
  }
  if (s.empty() || s[0] == '+' || s[0] == '-') return false;  // one sign only
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x, format);
  if (ec != std::errc{} || end != s.data() + s.size()) return false;
  if (negative) x = -x;
  return true;
}

bool parse_csv_number(std::string_view s, double& x) { return parse_strtod_form(s, x) && std::isfinite(x); }

CsvTable read_csv_table(const std::filesystem::path& path, std::string_view header, CsvOptions options) {
  CsvTable t;
  t.file = path.string();
  LineReader in(path);
  std::string line;
  const auto next = [&] { return in.next(line); };
  if (options.comment_line) {
    if (!next()) t.fail(1, "empty file");
    if (!line.starts_with('#')) t.fail(in.line_number(), "expected a '#' comment line");
    t.comment = line;
  }
  if (!next()) t.fail(in.line_number() + 1, "no header line");
  if (line != header)
    t.fail(in.line_number(), "header " + quoted_excerpt(line, std::max(kEchoBytes, header.size())) +
                                 ", expected '" + std::string(header) + "'");
  const std::vector<std::string_view> names = split_csv_fields(header);
  t.columns = names.size();
  while (next()) {
    const std::size_t n = in.line_number();
    if (line.empty()) continue;
    const std::vector<std::string_view> fields = split_csv_fields(line);
    if (fields.size() != t.columns)
      t.fail(n, std::to_string(fields.size()) + " fields, expected " + std::to_string(t.columns));
    for (std::size_t c = 0; c < t.columns; ++c) {
      double x = 0.0;
      if (!parse_csv_number(fields[c], x))
        t.fail(n, std::string(names[c]) + ": " + quoted_excerpt(fields[c]) + " is not a number");
      t.values.push_back(x);
    }
    if (options.increasing_first_column && !t.lines.empty() &&
        t.values[t.values.size() - t.columns] < t.row(t.size() - 1)[0])
      t.fail(n, std::string(names[0]) + " goes backwards");
    t.lines.push_back(n);
  }
  return t;
}

}  // namespace uavkf::io
