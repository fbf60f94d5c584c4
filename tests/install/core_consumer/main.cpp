// A downstream program on uavkf::core alone: a constant-velocity KF step in 2-D and a
// chi-square quantile (header-only).
#include <uavkf/core.hpp>

int main() {
  using namespace uavkf;
  Kf kf{ConstantVelocity<2>{}};
  Gaussian<Vec<4>> belief{Vec<4>::Zero(), Mat<4, 4>::Identity()};
  if (kf.predict(belief, 0.1) != Status::Accepted) return 1;
  const auto report =
      kf.update(belief, PositionMeasurement<2>{}, Vec<2>(0.5, -0.2), Mat<2, 2>::Identity() * 0.04);
  const double gate = chi_square_quantile(0.95, 1.0);
  return report.status == Status::Accepted && gate > 3.84 && gate < 3.85 ? 0 : 1;
}
