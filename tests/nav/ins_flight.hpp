#pragma once
// Simulated flights through an INS filter, for the INS tests: each aiding sample fused at the
// IMU sample that follows its validity time, the error against the truth and its NEES
// recorded at every truth sample.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/eval/nees.hpp"
#include "uavkf/eval/rmse.hpp"
#include "uavkf/nav/ins/ins_filter.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::nav::testing {

using Quat = Eigen::Quaterniond;

struct NoHook {
  template <class... A>
  void operator()(A&&...) const {}
};

struct Flight {
  std::vector<double> t;
  std::vector<Vec<9>> error;  ///< p, v, δθ (estimate ⊟ truth)
  std::vector<double> nees;   ///< of the 9 states
};

// Fuses a simulated log; on_imu(ins, imu) runs after each prediction, on_truth(ins, truth)
// at each truth sample. Filters with the magnetic-field states fuse the three-axis field,
// the others the heading.
template <class Ins = InsEkf, class OnImu = NoHook, class OnTruth = NoHook>
Flight fly(const sim::SimulationConfig& c, InsParams p = {}, OnImu on_imu = {}, OnTruth on_truth = {},
           const InsAids& aids = {}) {
  const FlightLog log = sim::simulate(c);
  p.declination_rad = c.mag.declination_rad;
  Ins ins(p, aids);
  const Vec<3> p0 = log.gnss.empty() ? log.truth[0].p_n : log.gnss[0].p_n;
  EXPECT_EQ(ins.initialise(log.imu[0], &log.mag[0].field_b_gauss, p0, 2.0), Status::Accepted);
  Flight out;
  std::size_t g = 0, b = 0, m = 0, r = 0, f = 0, u = 0, t = 0;
  auto until = [](const auto& stream, std::size_t& i, double t_s, auto&& fuse) {
    for (; i < stream.size() && stream[i].t_s <= t_s + 1e-9; ++i) fuse(stream[i]);
  };
  for (std::size_t k = 1; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    EXPECT_EQ(ins.predict(s), Status::Accepted);
    on_imu(ins, s);
    until(log.gnss, g, s.t_s, [&](const GnssSample& x) { ins.fuse(x); });
    until(log.baro, b, s.t_s, [&](const BaroSample& x) { ins.fuse(x); });
    until(log.mag, m, s.t_s, [&](const MagSample& x) { ins.fuse(x); });
    until(log.range, r, s.t_s, [&](const RangeSample& x) { ins.fuse(x); });
    until(log.flow, f, s.t_s, [&](const FlowSample& x) { ins.fuse(x); });
    until(log.uwb, u, s.t_s, [&](const UwbSample& x) {
      for (const UwbAnchor& a : log.uwb_anchors)
        if (a.id == x.anchor) ins.fuse(UwbAnchoredRange{x, a.p_n});
    });
    while (t + 1 < log.truth.size() && log.truth[t].t_s < s.t_s - 1e-9) ++t;
    if (std::abs(log.truth[t].t_s - s.t_s) > 1e-9) continue;
    const auto& x = ins.belief().mean;
    const TruthSample& truth = log.truth[t];
    on_truth(ins, truth);
    Vec<9> e;
    e << x.template get<kPos>() - truth.p_n, x.template get<kVel>() - truth.v_n,
        so3::log<double>(Quat(truth.q_nb.conjugate() * x.template get<kAtt>()));
    out.t.push_back(s.t_s);
    out.error.push_back(e);
    out.nees.push_back(eval::nees(e, ins.belief().cov.template topLeftCorner<9, 9>()));
  }
  return out;
}

struct Rmse {
  double position_m, velocity_mps, attitude_deg;
};

inline Rmse rmse(const Flight& f, double from_s, double to_s = 1e9) {
  eval::Rmse p, v, a;
  for (std::size_t k = 0; k < f.t.size(); ++k) {
    if (f.t[k] < from_s || f.t[k] >= to_s) continue;
    p.add(f.error[k].head<3>());
    v.add(f.error[k].segment<3>(3));
    a.add(f.error[k].tail<3>());
  }
  return {p.value(), v.value(), a.value() * 180.0 / M_PI};
}

inline sim::SimulationConfig figure_eight(std::uint64_t seed, double duration_s) {
  sim::SimulationConfig c;
  c.trajectory = sim::FigureEight{Vec<3>{0.0, 0.0, -2.0}, 4.0, 15.0};
  c.initial.p_n = Vec<3>{0.0, 0.0, -2.0};
  c.duration_s = duration_s;
  c.seed = seed;
  c.wind.mean_n_mps = Vec<3>{3.0, 0.0, 0.0};
  c.flow.enabled = c.range.enabled = false;
  return c;
}

}  // namespace uavkf::nav::testing
