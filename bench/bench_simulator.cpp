// The simulator's speed: a 60 s figure-eight flight with every sensor on (IMU 250 Hz, GNSS,
// barometer, magnetometer, range finder, optical flow, UWB to four anchors, battery monitor),
// light Dryden turbulence, and the closed loop at 1 kHz, reported as simulated seconds per
// wall-clock second (the `sim_s_per_s` counter) besides the time per flight.
#include "common.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf_bench {
namespace {

void simulate_60s(benchmark::State& state) {
  uavkf::sim::SimulationConfig c;
  c.trajectory = uavkf::sim::FigureEight{Vec<3>{0.0, 0.0, -2.0}, 4.0, 15.0};
  c.initial.p_n = Vec<3>{0.0, 0.0, -2.0};
  c.duration_s = 60.0;
  c.wind.mean_n_mps = Vec<3>{3.0, 0.0, 0.0};
  c.wind.turbulence.wind_speed_20ft_mps = 7.7;
  c.uwb.enabled = true;
  c.uwb.anchors = {
      {0, Vec<3>{6, 6, 0}}, {1, Vec<3>{-6, 6, -3}}, {2, Vec<3>{-6, -6, 0}}, {3, Vec<3>{6, -6, -3}}};
  std::size_t samples = 0;
  for (auto _ : state) {
    const uavkf::FlightLog log = uavkf::sim::simulate(c);
    samples += log.imu.size();
    benchmark::DoNotOptimize(log.imu.back().gyro_radps);
  }
  state.counters["sim_s_per_s"] =
      benchmark::Counter(c.duration_s, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["imu_samples"] = static_cast<double>(samples) / static_cast<double>(state.iterations());
}

const bool registered = [] {
  benchmark::RegisterBenchmark("Simulator/figure_eight_60s_all_sensors", simulate_60s)
      ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace uavkf_bench
