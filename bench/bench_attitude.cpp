// Attitude estimators per IMU sample, 6D and 9D: the Kalman AHRS (MEKF, quaternion UKF) and
// the complementary baselines (Madgwick, Mahony). Samples come from a ring generated once: a
// smooth multi-axis rotation played forward, then back with the rate negated, so the attitude
// is continuous across the ring's wrap (gyro + accelerometer + magnetometer with noise); the
// estimators run their ordinary steady-state path, magnetometer checks included.
#include "common.hpp"
#include "uavkf/nav/kalman_ahrs.hpp"
#include "uavkf/nav/madgwick.hpp"
#include "uavkf/nav/mahony.hpp"

namespace uavkf_bench {
namespace {

using uavkf::nav::Quat;
using Vec3 = Vec<3>;

struct ImuRing {
  std::vector<Vec3> gyro, accel, mag;
  static constexpr double kDt = 1.0 / 285.714;  // BROAD's rate
  ImuRing() {
    std::mt19937_64 rng(4);
    std::normal_distribution<double> n(0.0, 1.0);
    const Vec3 field{0.2, 0.0, 0.45};
    std::vector<Quat> path{Quat::Identity()};
    std::vector<Vec3> rates;
    for (std::size_t k = 0; k < kRing / 2; ++k) {
      const double t = static_cast<double>(k) * kDt;
      rates.push_back(0.8 * Vec3(std::sin(0.7 * t), std::cos(0.5 * t), 0.6 * std::sin(0.3 * t)));
      path.push_back((path.back() * uavkf::so3::exp<double>(Vec3(rates.back() * kDt))).normalized());
    }
    auto add = [&](const Quat& q, const Vec3& omega) {
      gyro.push_back(omega + 0.004 * std::sqrt(285.714) * Vec3(n(rng), n(rng), n(rng)));
      accel.push_back(q.conjugate() * Vec3(0, 0, -9.81) + 0.05 * Vec3(n(rng), n(rng), n(rng)));
      mag.push_back(q.conjugate() * field + 0.002 * Vec3(n(rng), n(rng), n(rng)));
    };
    for (std::size_t k = 0; k < kRing / 2; ++k) add(path[k + 1], rates[k]);   // forward
    for (std::size_t k = kRing / 2; k-- > 0;) add(path[k], Vec3(-rates[k]));  // and back
  }
};

const ImuRing& ring() {
  static const ImuRing r;
  return r;
}

template <class Ahrs>
void kalman(benchmark::State& state, bool nine_d) {
  const ImuRing& r = ring();
  Ahrs ahrs;
  std::size_t i = 0;
  for (int k = 0; k < kWarmup; ++k, i = next(i))
    ahrs.update(r.gyro[i], r.accel[i], nine_d ? &r.mag[i] : nullptr, r.kDt);
  for (auto _ : state) {
    benchmark::DoNotOptimize(ahrs.update(r.gyro[i], r.accel[i], nine_d ? &r.mag[i] : nullptr, r.kDt));
    i = next(i);
  }
  benchmark::DoNotOptimize(ahrs.attitude());
}

template <class Filter>
void complementary(benchmark::State& state, Filter filter, bool nine_d) {
  const ImuRing& r = ring();
  std::size_t i = 0;
  for (int k = 0; k < kWarmup; ++k, i = next(i)) filter.update(r.gyro[i], r.accel[i], r.mag[i], r.kDt);
  for (auto _ : state) {
    if (nine_d) {
      benchmark::DoNotOptimize(filter.update(r.gyro[i], r.accel[i], r.mag[i], r.kDt));
    } else {
      benchmark::DoNotOptimize(filter.update(r.gyro[i], r.accel[i], r.kDt));
    }
    i = next(i);
  }
  benchmark::DoNotOptimize(filter.q_nb());
}

const bool registered = [] {
  for (const bool nine_d : {false, true}) {
    const std::string d = nine_d ? "9D" : "6D";
    benchmark::RegisterBenchmark(("Attitude/MEKF/" + d).c_str(), [nine_d](benchmark::State& s) {
      kalman<uavkf::nav::AttitudeMekf>(s, nine_d);
    });
    benchmark::RegisterBenchmark(("Attitude/UKF/" + d).c_str(), [nine_d](benchmark::State& s) {
      kalman<uavkf::nav::AttitudeUkf>(s, nine_d);
    });
    benchmark::RegisterBenchmark(("Attitude/Madgwick/" + d).c_str(), [nine_d](benchmark::State& s) {
      complementary(s, uavkf::nav::Madgwick({.beta = 0.12}), nine_d);
    });
    benchmark::RegisterBenchmark(("Attitude/Mahony/" + d).c_str(), [nine_d](benchmark::State& s) {
      complementary(s, uavkf::nav::Mahony({.kp = 0.74, .ki = 0.0012}), nine_d);
    });
  }
  return true;
}();

}  // namespace
}  // namespace uavkf_bench
