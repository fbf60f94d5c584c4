#include "uavkf/io/thrust_stand_csv.hpp"

#include <numbers>
#include <sstream>

#include "csv_table.hpp"

namespace uavkf::io {

ThrustStandSweep read_thrust_stand_csv(const std::filesystem::path& file) {
  const CsvTable t = read_csv_table(file, kThrustStandHeader, {});
  if (t.size() == 0) t.fail(2, "no rows");
  constexpr double kGramForce = 9.80665e-3;  // N
  constexpr double kRpm = 2.0 * std::numbers::pi / 60.0;
  ThrustStandSweep sweep{file.string(), {}};
  sweep.samples.reserve(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double* r = t.row(k);
    const auto number = [](double x) { return (std::ostringstream{} << x).str(); };
    if (r[1] < 0.0 || r[1] > 65535.0) t.fail(t.lines[k], "pwm: " + number(r[1]) + " is outside 0..65535");
    for (int i = 0; i < 4; ++i)
      if (r[3 + i] < 0.0)
        t.fail(t.lines[k], "rpm" + std::to_string(i + 1) + ": " + number(r[3 + i]) + " is negative");
    sweep.samples.push_back({.thrust_n = r[0] * kGramForce,
                             .pwm = r[1],
                             .rotor_speed_radps = Vec<4>(r[3], r[4], r[5], r[6]) * kRpm,
                             .voltage_v = r[7],
                             .current_a = r[8],
                             .power_w = r[9],
                             .line = t.lines[k]});
  }
  return sweep;
}

}  // namespace uavkf::io
