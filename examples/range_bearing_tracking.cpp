// Track a target with a UKF from range-bearing measurements, gating outliers.
// Model: state x = [px, py, vx, vy] (m, m/s), constant velocity with white acceleration noise
// q = 0.1 m²/s³; a sensor at the origin measures range (σ = 1 m) and bearing (σ = 0.5°).
#include <cmath>
#include <cstdio>
#include <numbers>

#include <uavkf/uavkf.hpp>

int main() {
  using namespace uavkf;
  const Ukf ukf{ConstantVelocity<2>{.q = 0.1}};
  const RangeBearing radar;  // sensor at the origin; the bearing residual wraps at ±π
  const double bearing_sigma = 0.5 * std::numbers::pi / 180.0;
  const Mat<2, 2> R = Vec<2>(1.0, bearing_sigma * bearing_sigma).asDiagonal();
  Gaussian<Vec<4>> belief{Vec<4>(100, 0, 0, 5), Vec<4>(25, 25, 4, 4).asDiagonal()};
  ChiSquareGate gate(0.9973);

  for (int k = 1; k <= 50; ++k) {
    if (ukf.predict(belief, 0.1) != Status::Accepted) return 1;
    const Vec<4> truth(100.0, 0.5 * k, 0.0, 5.0);
    Vec<2> z = radar(truth);
    if (k == 25) z(0) += 50.0;  // a 50 m range outlier
    const UpdateReport<2> r = ukf.update(belief, radar, z, R, gate);
    if (r.status != Status::Accepted)
      std::printf("step %d: %s (NIS %.1f)\n", k, to_string(r.status).data(), r.nis);
  }
  std::printf("position (%.2f, %.2f) m, σ = %.2f m\n", belief.mean(0), belief.mean(1),
              std::sqrt(belief.cov(0, 0)));
}
