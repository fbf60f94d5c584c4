#pragma once
// A battery cell's open-circuit voltage against its state of charge, linearly interpolated
// between breakpoints: what the simulator's pack model (sim/battery.hpp) and the SOC estimator
// (sysid/battery_soc.hpp) share. The interpolation is templated on the scalar so that the
// estimator's measurement model is differentiated automatically (core/dual.hpp).
#include <algorithm>
#include <cstddef>
#include <vector>

namespace uavkf {

/// Per-cell open-circuit voltage against SOC.
struct OcvTable {
  std::vector<double> soc;     ///< breakpoints, strictly increasing, first 0, last 1
  std::vector<double> cell_v;  ///< OCV at each breakpoint, V, strictly increasing
};

/// OCV of one cell at soc (clamped to [0, 1]), V. S is double or a dual number (its value()
/// picks the segment, whose slope is the derivative).
template <class S>
S cell_ocv_v(const OcvTable& table, const S& soc) {
  double s;
  if constexpr (requires { soc.value(); }) {
    s = soc.value();
  } else {
    s = soc;
  }
  if (s <= 0.0) return S(table.cell_v.front());
  if (s >= 1.0) return S(table.cell_v.back());
  // Segment [i, i + 1] holding soc; soc = 1 falls in the last one.
  const auto upper = std::upper_bound(table.soc.begin() + 1, table.soc.end() - 1, s);
  const auto i = static_cast<std::size_t>(upper - table.soc.begin()) - 1;
  const S t = (soc - table.soc[i]) / (table.soc[i + 1] - table.soc[i]);
  return table.cell_v[i] + t * (table.cell_v[i + 1] - table.cell_v[i]);
}

}  // namespace uavkf
