// The error-state INS per operation: one IMU prediction (16 error states), one GNSS update
// (position + velocity: six gated scalar rows), one barometer and one magnetometer heading
// update. The filter is run on a simulated hover log first, so its covariance is in steady
// state; each benchmark then repeats its operation on a copy of that filter, cycling through
// the log's samples (the covariance stays bounded: the updates are the filter's own).
// The covariance step of the prediction alone, F P Fᵀ + Q with the mechanisation's F, is timed
// dense and with F's identity rows skipped (InsMechanisation::kDynamicDof), the EKF's path.
#include "common.hpp"
#include "uavkf/nav/ins/ins_filter.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf_bench {
namespace {

using uavkf::nav::InsEkf;

struct InsSetup {
  uavkf::FlightLog log;
  InsEkf ins;
  InsSetup() {
    uavkf::sim::SimulationConfig c;
    c.duration_s = 20.0;
    log = uavkf::sim::simulate(c);
    ins.initialise(log.imu[0], &log.mag[0].field_b_gauss, log.gnss[0].p_n, 2.0);
    std::size_t g = 0, b = 0, m = 0;
    for (std::size_t k = 1; k < log.imu.size(); ++k) {
      ins.predict(log.imu[k]);
      for (; g < log.gnss.size() && log.gnss[g].t_s <= log.imu[k].t_s; ++g) ins.fuse(log.gnss[g]);
      for (; b < log.baro.size() && log.baro[b].t_s <= log.imu[k].t_s; ++b) ins.fuse(log.baro[b]);
      for (; m < log.mag.size() && log.mag[m].t_s <= log.imu[k].t_s; ++m) ins.fuse(log.mag[m]);
    }
  }
};

const InsSetup& setup() {
  static const InsSetup s;
  return s;
}

template <class Op>
void run(benchmark::State& state, Op op) {
  InsEkf ins = setup().ins;
  std::size_t i = 0;
  for (auto _ : state) op(ins, i++);
  benchmark::DoNotOptimize(ins.belief().mean.get<0>());
}

const bool registered = [] {
  benchmark::RegisterBenchmark("INS/imu_predict", [](benchmark::State& s) {
    const auto& imu = setup().log.imu;
    run(s, [&](InsEkf& ins, std::size_t i) { benchmark::DoNotOptimize(ins.predict(imu[i % imu.size()])); });
  });
  // The covariance step alone, on the steady-state belief with one sample's F (its cost does
  // not depend on the values); each iteration starts from that belief again (a 16×16 copy).
  auto covariance_step = [](benchmark::State& s, auto rows) {
    const uavkf::ImuSample& u = setup().log.imu.back();
    const InsEkf::Belief b0 = setup().ins.belief();
    uavkf::nav::InsMechanisation m;
    m.delta_angle = u.delta_angle_rad;
    m.delta_velocity = u.delta_velocity_mps;
    Mat<uavkf::nav::kInsDof, uavkf::nav::kInsDof> F;
    const uavkf::nav::InsState x = m(b0.mean, u.dt_s, &F);
    const Mat<uavkf::nav::kInsDof, uavkf::nav::kInsDof> Q = m.Q(u.dt_s);
    for (auto _ : s) {
      InsEkf::Belief b = b0;
      benchmark::DoNotOptimize(uavkf::commit_jacobian_prediction<decltype(rows)::value>(b, x, F, Q, nullptr));
      benchmark::DoNotOptimize(b.cov.data());
    }
  };
  benchmark::RegisterBenchmark("INS/covariance_step/dense", [=](benchmark::State& s) {
    covariance_step(s, std::integral_constant<int, uavkf::Dynamic>{});
  });
  benchmark::RegisterBenchmark("INS/covariance_step/identity_rows_skipped", [=](benchmark::State& s) {
    covariance_step(s, std::integral_constant<int, uavkf::nav::InsMechanisation::kDynamicDof>{});
  });
  benchmark::RegisterBenchmark("INS/gnss_update", [](benchmark::State& s) {
    const auto& gnss = setup().log.gnss;
    run(s, [&](InsEkf& ins, std::size_t i) {
      benchmark::DoNotOptimize(ins.fuse(gnss[gnss.size() - 1 - i % 8]));
    });
  });
  benchmark::RegisterBenchmark("INS/baro_update", [](benchmark::State& s) {
    const auto& baro = setup().log.baro;
    run(s, [&](InsEkf& ins, std::size_t i) {
      benchmark::DoNotOptimize(ins.fuse(baro[baro.size() - 1 - i % 8]));
    });
  });
  benchmark::RegisterBenchmark("INS/mag_heading_update", [](benchmark::State& s) {
    const auto& mag = setup().log.mag;
    run(s,
        [&](InsEkf& ins, std::size_t i) { benchmark::DoNotOptimize(ins.fuse(mag[mag.size() - 1 - i % 8])); });
  });
  return true;
}();

}  // namespace
}  // namespace uavkf_bench
