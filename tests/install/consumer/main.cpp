// A downstream program: one KF step and a chi-square quantile (compiled part of the library).
#include <uavkf/uavkf.hpp>

int main() {
  using namespace uavkf;
  Kf kf{ConstantVelocity<1>{.q = 0.1}};
  Gaussian<Vec<2>> belief{Vec<2>::Zero(), Mat<2, 2>::Identity()};
  if (kf.predict(belief, 0.1) != Status::Accepted) return 1;
  const auto report = kf.update(belief, PositionMeasurement<1>{}, Vec<1>(0.5), Mat<1, 1>(0.04));
  const bool quantile_ok = chi_square_quantile(0.95, 1.0) > 3.84 && chi_square_quantile(0.95, 1.0) < 3.85;
  return report.status == Status::Accepted && quantile_ok ? 0 : 1;
}
