#include "csv_table.hpp"

#include <charconv>
#include <cmath>
#include <fstream>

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

bool parse_csv_number(std::string_view s, double& x) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  return ec == std::errc{} && end == s.data() + s.size() && std::isfinite(x);
}

CsvTable read_csv_table(const std::filesystem::path& path, std::string_view header, CsvOptions options) {
  CsvTable t;
  t.file = path.string();
  std::ifstream in(path);
  if (!in) throw FormatError(t.file + ": cannot open");
  std::string line;
  std::size_t n = 0;
  const auto next = [&] {
    if (!std::getline(in, line)) return false;
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  if (options.comment_line) {
    if (!next()) t.fail(1, "empty file");
    if (!line.starts_with('#')) t.fail(n, "expected a '#' comment line");
    t.comment = line;
  }
  if (!next()) t.fail(n + 1, "no header line");
  if (line != header) t.fail(n, "header '" + line + "', expected '" + std::string(header) + "'");
  const std::vector<std::string_view> names = split_csv_fields(header);
  t.columns = names.size();
  while (next()) {
    if (line.empty()) continue;
    const std::vector<std::string_view> fields = split_csv_fields(line);
    if (fields.size() != t.columns)
      t.fail(n, std::to_string(fields.size()) + " fields, expected " + std::to_string(t.columns));
    for (std::size_t c = 0; c < t.columns; ++c) {
      double x = 0.0;
      if (!parse_csv_number(fields[c], x))
        t.fail(n, std::string(names[c]) + ": '" + std::string(fields[c]) + "' is not a number");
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
