// The fusion time horizon (nav/fusion_horizon.hpp) and its parts: the ring buffer's order and
// overflow; on simulated flights with sensor latency, the delayed estimate against the
// offline filter that fuses by validity time, the output predictor's current-time estimate
// against fusing each sample on arrival, out-of-order arrival, too-late samples, full
// buffers, a new sample type by one overload, and no heap allocation in push / push_imu.
//
// In the allocation binary: allocations are counted by operator new and by Eigen
// (tests/support/counting_allocator.hpp).
#include "support/counting_allocator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/core/ring_buffer.hpp"
#include "uavkf/nav/fusion_horizon.hpp"
#include "uavkf/nav/ins/ins_filter.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::nav {

// A new sensor for the horizon is one overload beside the estimator (found by ADL, so it is
// declared in uavkf::nav itself, not in the test namespace below): a height sensor over
// the flat ground at z = 0, h = −p_z (made here from the range finder's r · cos(tilt)).
struct HeightSample {
  double t_s, t_received_s, height_m;
};
struct RangeAsHeight {
  static constexpr int kDim = 1;
  Vec<1> operator()(const InsState& x, Mat<1, kInsDof>* H = nullptr) const {
    if (H) {
      H->setZero();
      (*H)(0, kPos.offset + 2) = -1.0;
    }
    return Vec<1>(-x.get<kPos>().z());
  }
};
UpdateReport<1> fuse(InsEkf& e, const HeightSample& h) {
  return e.fuse(RangeAsHeight{}, Vec<1>(h.height_m), Mat<1, 1>::Constant(0.05 * 0.05));
}

namespace test_fusion_horizon {

using Quat = Eigen::Quaterniond;

// ---------------------------------------------------------------------------------------
// Ring buffer

struct Stamped {
  double t_s = 0.0;
  int id = 0;
};

TEST(RingBuffer, PushAndPopKeepArrivalOrderAcrossTheWrap) {
  RingBuffer<Stamped, 4> b;
  EXPECT_TRUE(b.empty());
  for (int i = 0; i < 3; ++i) EXPECT_EQ(b.push({double(i), i}), RingInsert::Inserted);
  b.pop_oldest();
  b.pop_oldest();  // the oldest now sits at storage index 2: the next pushes wrap
  for (int i = 3; i < 6; ++i) EXPECT_EQ(b.push({double(i), i}), RingInsert::Inserted);
  ASSERT_TRUE(b.full());
  for (std::size_t i = 0; i < b.size(); ++i) EXPECT_EQ(b[i].id, 2 + int(i));
  EXPECT_EQ(b.oldest().id, 2);
  EXPECT_EQ(b.newest().id, 5);
  b.clear();
  EXPECT_TRUE(b.empty());
  b.pop_oldest();  // no-op when empty
  EXPECT_TRUE(b.empty());
}

TEST(RingBuffer, PushOnAFullBufferDropsTheOldestAndSaysSo) {
  RingBuffer<Stamped, 3> b;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(b.push({double(i), i}), RingInsert::Inserted);
  EXPECT_EQ(b.push({3.0, 3}), RingInsert::DroppedOldest);
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(b[0].id, 1);
  EXPECT_EQ(b[2].id, 3);
}

TEST(RingBuffer, SortedInsertPutsLateArrivalsInTimeOrderStably) {
  RingBuffer<Stamped, 8> b;
  b.push({-1.0, -1});
  b.push({-1.0, -1});
  b.pop_oldest();
  b.pop_oldest();  // start off storage index 0, so the insertions cross the wrap
  const Stamped arrivals[] = {{0.3, 0}, {0.1, 1}, {0.4, 2}, {0.2, 3}, {0.2, 4}, {0.0, 5}, {0.35, 6}};
  for (const Stamped& s : arrivals) EXPECT_EQ(b.insert_sorted(s), RingInsert::Inserted);
  const int expected[] = {5, 1, 3, 4, 0, 6, 2};  // equal times (ids 3, 4) keep arrival order
  ASSERT_EQ(b.size(), 7u);
  for (std::size_t i = 0; i < b.size(); ++i) EXPECT_EQ(b[i].id, expected[i]) << "position " << i;
}

TEST(RingBuffer, SortedInsertIntoAFullBufferDropsTheOldestOrTheNewcomer) {
  RingBuffer<Stamped, 3> b;
  for (int i = 1; i <= 3; ++i) b.insert_sorted({double(i), i});
  EXPECT_EQ(b.insert_sorted({2.5, 25}), RingInsert::DroppedOldest);  // 1 goes
  EXPECT_EQ(b[0].id, 2);
  EXPECT_EQ(b[1].id, 25);
  EXPECT_EQ(b[2].id, 3);
  EXPECT_EQ(b.insert_sorted({0.5, 5}), RingInsert::DroppedNew);  // older than everything kept
  EXPECT_EQ(b.size(), 3u);
  EXPECT_EQ(b[0].id, 2);
}

// Every permutation drawn of 0..15, inserted at every start offset of the storage, comes
// out sorted.
TEST(RingBuffer, SortedInsertSortsRandomPermutationsAtEveryOffset) {
  std::mt19937_64 rng(7);
  for (int offset = 0; offset < 16; ++offset) {
    for (int trial = 0; trial < 20; ++trial) {
      RingBuffer<Stamped, 16> b;
      for (int k = 0; k < offset; ++k) b.push({});
      for (int k = 0; k < offset; ++k) b.pop_oldest();
      std::vector<int> order(16);
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), rng);
      for (int v : order) ASSERT_EQ(b.insert_sorted({double(v), v}), RingInsert::Inserted);
      for (int k = 0; k < 16; ++k) ASSERT_EQ(b[std::size_t(k)].id, k) << "offset " << offset;
    }
  }
}

// ---------------------------------------------------------------------------------------
// Output predictor alone

// GIVEN an output predictor at rest at the origin, level, fed a still IMU at 250 Hz
// WHEN the estimator, 0.25 s behind, says it is at (1, 0, 0) m, yawed by 0.1 rad
// THEN the output converges on it with PX4's gains (τ_vel = τ_pos = 0.25 s): the
//   proportional path takes most of the step within 1 s, then PX4's integral path (gain
//   k²/10, there to take out a steady drift) leaves a small overshoot that decays with a
//   time constant of 10 τ = 2.5 s. Measured (printout): 0.064 m at 2 s, 0.027 m at 4 s,
//   0.0018 m at 10 s, overshoot 0.07 m; bounds 0.1, 0.05 and 0.005 m, overshoot 0.15 m
//   (about twice the measured values: a wrong gain or sign misses them by far more).
// AND the yaw converges (delay-scaled gain ½ Δt / 0.25 s: a time constant of ~0.5 s from
//   the 0.1 rad step): measured 2.5e-3 rad at 1 s, 1.4e-7 rad at 4 s; bounds 1e-2 and 1e-5
// AND it moves smoothly: no step between IMU samples above 2 cm (a 1 m jump, spread).
TEST(OutputPredictor, ConvergesOnTheDelayedStateSmoothly) {
  constexpr double dt = 0.004, g = 9.80665;
  OutputPredictor<80> op;
  op.align(0.0, InsState(Vec<3>::Zero(), Vec<3>::Zero(), Quat::Identity(), Vec<3>::Zero(), Vec<3>::Zero(),
                         Vec<1>::Zero()));
  const Quat yawed(Eigen::AngleAxisd(0.1, Vec<3>::UnitZ()));
  const InsState target(Vec<3>(1.0, 0.0, 0.0), Vec<3>::Zero(), yawed, Vec<3>::Zero(), Vec<3>::Zero(),
                        Vec<1>::Zero());
  double overshoot = 0.0, max_step = 0.0, at2 = 0.0, at4 = 0.0, at10 = 0.0, yaw1 = 0.0, yaw4 = 0.0,
         last_x = 0.0;
  for (int k = 1; k <= 2500; ++k) {
    const double t = k * dt;
    ImuSample imu{t, dt, Vec<3>::Zero(), Vec<3>(0, 0, -g), Vec<3>::Zero(), Vec<3>(0.0, 0.0, -g * dt)};
    ASSERT_EQ(op.propagate(imu), Status::Accepted);
    if (k > 62) {
      EXPECT_TRUE(op.correct((k - 62) * dt, dt, target));
    }
    const NavOutput& o = op.output();
    overshoot = std::max(overshoot, o.p_n.x() - 1.0);
    max_step = std::max(max_step, std::abs(o.p_n.x() - last_x));
    last_x = o.p_n.x();
    const double yaw = so3::log<double>(Quat(yawed.conjugate() * o.q_nb)).norm();
    if (k == 250) yaw1 = yaw;
    if (k == 500) at2 = std::abs(o.p_n.x() - 1.0);
    if (k == 1000) at4 = std::abs(o.p_n.x() - 1.0), yaw4 = yaw;
    if (k == 2500) at10 = std::abs(o.p_n.x() - 1.0);
  }
  std::printf(
      "output predictor step: |e_p| %.4f m at 2 s, %.4f m at 4 s, %.5f m at 10 s, overshoot %.3f m, "
      "max step %.4f m; yaw error %.2e rad at 1 s, %.2e rad at 4 s\n",
      at2, at4, at10, overshoot, max_step, yaw1, yaw4);
  EXPECT_LT(at2, 0.1);
  EXPECT_LT(at4, 0.05);
  EXPECT_LT(at10, 0.005);
  EXPECT_LT(overshoot, 0.15);
  EXPECT_LT(max_step, 0.02);
  EXPECT_LT(yaw1, 1e-2);
  EXPECT_LT(yaw4, 1e-5);
  EXPECT_FALSE(op.correct(100.0, dt, target));  // no history entry at that time: nothing done
  EXPECT_FALSE(op.tracking().corrected);
}

// ---------------------------------------------------------------------------------------
// Simulated flights

constexpr double kHorizon = 0.25;  // s; ≥ the largest latency below (GNSS 0.2 s)

// The figure-eight of tests/nav/test_ins_ekf.cpp (3 m/s wind, MEMS IMU at 250 Hz, GNSS 5 Hz,
// baro 50 Hz, mag 100 Hz) with the latencies of a real receiver and sensor bus.
sim::SimulationConfig flight(double duration_s, bool with_range = false, double gnss_latency_s = 0.2) {
  sim::SimulationConfig c;
  c.trajectory = sim::FigureEight{Vec<3>{0.0, 0.0, -2.0}, 4.0, 15.0};
  c.initial.p_n = Vec<3>{0.0, 0.0, -2.0};
  c.duration_s = duration_s;
  c.seed = 1;
  c.wind.mean_n_mps = Vec<3>{3.0, 0.0, 0.0};
  c.flow.enabled = false;
  c.range.enabled = with_range;
  c.range.latency_s = 0.05;
  c.gnss.latency_s = gnss_latency_s;
  c.baro.latency_s = 0.1;
  c.mag.latency_s = 0.02;
  return c;
}

const FlightLog& log60() {
  static const FlightLog log = sim::simulate(flight(60.0));
  return log;
}

InsEkf initialised_ins(const FlightLog& log) {
  InsParams p;
  p.declination_rad = sim::MagParams{}.declination_rad;
  InsEkf ins(p);
  EXPECT_EQ(ins.initialise(log.imu[0], &log.mag[0].field_b_gauss, log.gnss[0].p_n, 2.0), Status::Accepted);
  return ins;
}

enum class Kind { Gnss, Baro, Mag, Range };
struct Arrival {
  double t_s;  ///< when it reaches the estimator
  Kind kind;
  std::size_t index;
};

// The log's arrival times (t_received_s = t_s + latency), in arrival order.
std::vector<Arrival> arrivals(const FlightLog& log) {
  std::vector<Arrival> a;
  for (std::size_t i = 0; i < log.gnss.size(); ++i) a.push_back({log.gnss[i].t_received_s, Kind::Gnss, i});
  for (std::size_t i = 0; i < log.baro.size(); ++i) a.push_back({log.baro[i].t_received_s, Kind::Baro, i});
  for (std::size_t i = 0; i < log.mag.size(); ++i) a.push_back({log.mag[i].t_received_s, Kind::Mag, i});
  for (std::size_t i = 0; i < log.range.size(); ++i) a.push_back({log.range[i].t_received_s, Kind::Range, i});
  std::stable_sort(a.begin(), a.end(), [](const Arrival& x, const Arrival& y) { return x.t_s < y.t_s; });
  return a;
}

double validity(const FlightLog& log, const Arrival& a) {
  switch (a.kind) {
    case Kind::Gnss:
      return log.gnss[a.index].t_s;
    case Kind::Baro:
      return log.baro[a.index].t_s;
    case Kind::Mag:
      return log.mag[a.index].t_s;
    case Kind::Range:
      return log.range[a.index].t_s;
  }
  return 0.0;
}

// Arrivals out of order: every sample's latency drawn anew, uniform in [0, max_latency_s].
std::vector<Arrival> shuffled_arrivals(const FlightLog& log, double max_latency_s, std::uint64_t seed) {
  std::vector<Arrival> a = arrivals(log);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> latency(0.0, max_latency_s);
  for (Arrival& x : a) x.t_s = validity(log, x) + latency(rng);
  std::stable_sort(a.begin(), a.end(), [](const Arrival& x, const Arrival& y) { return x.t_s < y.t_s; });
  return a;
}

// Consecutive arrivals of one stream whose validity times go backwards.
int inversions(const FlightLog& log, const std::vector<Arrival>& a, Kind kind) {
  double last = -1e300;
  int n = 0;
  for (const Arrival& x : a) {
    if (x.kind != kind) continue;
    const double t = validity(log, x);
    n += t < last;
    last = std::max(last, t);
  }
  return n;
}

const TruthSample* truth_at(const FlightLog& log, double t) {
  auto it = std::lower_bound(log.truth.begin(), log.truth.end(), t - 1e-9,
                             [](const TruthSample& s, double v) { return s.t_s < v; });
  return it != log.truth.end() && std::abs(it->t_s - t) <= 1e-9 ? &*it : nullptr;
}

Vec<9> error(const Vec<3>& p, const Vec<3>& v, const Quat& q, const TruthSample& truth) {
  Vec<9> e;
  e << p - truth.p_n, v - truth.v_n, so3::log<double>(Quat(truth.q_nb.conjugate() * q));
  return e;
}

// RMS of position, velocity and attitude errors after the first 10 s (convergence).
struct Rms {
  double sp = 0.0, sv = 0.0, sa = 0.0;
  int n = 0;
  void add(double t, const Vec<9>& e) {
    if (t < 10.0) return;
    sp += e.head<3>().squaredNorm();
    sv += e.segment<3>(3).squaredNorm();
    sa += e.tail<3>().squaredNorm();
    ++n;
  }
  double pos() const { return std::sqrt(sp / n); }
  double vel() const { return std::sqrt(sv / n); }
  double att_deg() const { return std::sqrt(sa / n) * 180.0 / M_PI; }
};

Vec<17> flatten(const InsState& x) {
  Vec<17> f;
  f << x.get<kPos>(), x.get<kVel>(), x.get<kAtt>().coeffs(), x.get<kGyroBias>(), x.get<kAccelBias>(),
      x.get<kBaroBias>();
  return f;
}

template <class H>
void deliver(H& h, const FlightLog& log, const Arrival& a) {
  switch (a.kind) {
    case Kind::Gnss:
      h.push(log.gnss[a.index]);
      break;
    case Kind::Baro:
      h.push(log.baro[a.index]);
      break;
    case Kind::Mag:
      h.push(log.mag[a.index]);
      break;
    case Kind::Range:
      break;  // not a sample type of the default horizon
  }
}

struct HorizonRun {
  Rms output;   ///< output predictor vs truth, current time
  Rms delayed;  ///< estimator vs truth, delayed time
  Rms stale;    ///< the delayed estimate taken as the current one, vs truth at the current time
  double max_mean_deviation = 0.0;  ///< estimator vs the offline filter, max |coefficient|
  double max_cov_deviation = 0.0;
  double max_tracking_m = 0.0, mean_tracking_m = 0.0;  ///< output vs delayed state at each correction
  std::vector<Vec<27>> trace;                          ///< output (p, v, q) and delayed state, every IMU step
  SampleCounters gnss, baro, mag;
  std::size_t imu_overflows = 0;
  double final_lag_s = 0.0;
};

// The horizon over a log, arrivals delivered before the IMU sample of their arrival time; in
// lockstep, the offline filter of test_ins_ekf.cpp (fuses each sample at the IMU step that
// follows its validity time, GNSS first, then baro, then mag), skipping the GNSS samples
// `skip_gnss` marks, is stepped to the horizon's delayed time and compared.
HorizonRun run_horizon(const FlightLog& log, const std::vector<Arrival>& arr,
                       const std::vector<bool>& skip_gnss = {}) {
  FusionHorizon<InsEkf> h(initialised_ins(log), FusionHorizonParams{.horizon_s = kHorizon, .output = {}});
  InsEkf offline = initialised_ins(log);
  HorizonRun out;
  std::size_t next = 0, r = 1, g = 0, b = 0, m = 0;
  int tracked = 0;
  for (std::size_t k = 1; k < log.imu.size(); ++k) {
    const ImuSample& imu = log.imu[k];
    for (; next < arr.size() && arr[next].t_s <= imu.t_s + 1e-9; ++next) deliver(h, log, arr[next]);
    EXPECT_EQ(h.push_imu(imu), Status::Accepted);
    const double td = h.delayed_time_s();
    for (; r < log.imu.size() && log.imu[r].t_s <= td + 1e-9; ++r) {
      const ImuSample& s = log.imu[r];
      offline.predict(s);
      for (; g < log.gnss.size() && log.gnss[g].t_s <= s.t_s + 1e-9; ++g)
        if (skip_gnss.empty() || !skip_gnss[g]) offline.fuse(log.gnss[g]);
      for (; b < log.baro.size() && log.baro[b].t_s <= s.t_s + 1e-9; ++b) offline.fuse(log.baro[b]);
      for (; m < log.mag.size() && log.mag[m].t_s <= s.t_s + 1e-9; ++m) offline.fuse(log.mag[m]);
    }
    const InsEkf::Belief& est = h.estimator().belief();
    if (std::isfinite(td)) {
      out.max_mean_deviation = std::max(
          out.max_mean_deviation, (flatten(est.mean) - flatten(offline.belief().mean)).cwiseAbs().maxCoeff());
      out.max_cov_deviation =
          std::max(out.max_cov_deviation, (est.cov - offline.belief().cov).cwiseAbs().maxCoeff());
    }
    const NavOutput& o = h.output();
    Vec<27> tr;
    tr << o.p_n, o.v_n, o.q_nb.coeffs(), flatten(est.mean);
    out.trace.push_back(tr);
    if (const TruthSample* t = truth_at(log, imu.t_s)) {
      out.output.add(imu.t_s, error(o.p_n, o.v_n, o.q_nb, *t));
      out.stale.add(imu.t_s, error(est.mean.get<kPos>(), est.mean.get<kVel>(), est.mean.get<kAtt>(), *t));
    }
    if (const TruthSample* t = std::isfinite(td) ? truth_at(log, td) : nullptr)
      out.delayed.add(td, error(est.mean.get<kPos>(), est.mean.get<kVel>(), est.mean.get<kAtt>(), *t));
    if (h.output_tracking().corrected && td >= 10.0) {
      out.max_tracking_m = std::max(out.max_tracking_m, h.output_tracking().position_m);
      out.mean_tracking_m += h.output_tracking().position_m;
      ++tracked;
    }
  }
  out.mean_tracking_m /= std::max(tracked, 1);
  out.gnss = h.counters<GnssSample>();
  out.baro = h.counters<BaroSample>();
  out.mag = h.counters<MagSample>();
  out.imu_overflows = h.imu_overflows();
  out.final_lag_s = h.current_time_s() - h.delayed_time_s();
  // Conservation: every sample received is fused, dropped or still waiting.
  EXPECT_EQ(out.gnss.received,
            out.gnss.fused + out.gnss.too_late + out.gnss.overflowed + h.buffered<GnssSample>());
  EXPECT_EQ(out.baro.received,
            out.baro.fused + out.baro.too_late + out.baro.overflowed + h.buffered<BaroSample>());
  EXPECT_EQ(out.mag.received,
            out.mag.fused + out.mag.too_late + out.mag.overflowed + h.buffered<MagSample>());
  return out;
}

// The naive real-time filter: every sample fused when it arrives, as if valid now.
Rms run_on_arrival(const FlightLog& log, const std::vector<Arrival>& arr) {
  InsEkf ins = initialised_ins(log);
  Rms rms;
  std::size_t next = 0;
  for (std::size_t k = 1; k < log.imu.size(); ++k) {
    const ImuSample& imu = log.imu[k];
    ins.predict(imu);
    for (; next < arr.size() && arr[next].t_s <= imu.t_s + 1e-9; ++next) {
      const Arrival& a = arr[next];
      if (a.kind == Kind::Gnss) ins.fuse(log.gnss[a.index]);
      if (a.kind == Kind::Baro) ins.fuse(log.baro[a.index]);
      if (a.kind == Kind::Mag) ins.fuse(log.mag[a.index]);
    }
    if (const TruthSample* t = truth_at(log, imu.t_s)) {
      const InsState& x = ins.belief().mean;
      rms.add(imu.t_s, error(x.get<kPos>(), x.get<kVel>(), x.get<kAtt>(), *t));
    }
  }
  return rms;
}

const HorizonRun& in_order_run() {
  static const HorizonRun run = run_horizon(log60(), arrivals(log60()));
  return run;
}

// GIVEN a 60 s flight, GNSS 0.2 s late, baro 0.1 s, mag 0.02 s, a 0.25 s horizon
// WHEN the horizon runs the INS EKF at the delayed time
// THEN its estimate at every step equals the offline filter's that fuses by validity time,
//   mean and covariance, exactly: the horizon makes the same calls (predict with the same IMU
//   sample, then the same samples, GNSS, baro, mag, each in time order) on the same values,
//   so IEEE arithmetic gives the same bits (this build contracts no multiply-adds:
//   ISO C++, baseline x86-64). So the tolerance is 0: a scheduling error shows far above
//   rounding — every GNSS fix fused one IMU step late moved the offline position by 2.8 mm
//   at least (measured over this flight once both filters had fused the same fixes).
// AND nothing is dropped, and the estimator runs 0.25 s (plus less than one IMU step: the
//   horizon is 62.5 IMU samples) behind.
TEST(FusionHorizon, DelayedEstimateIsTheOfflineFiltersOperationForOperation) {
  const HorizonRun& run = in_order_run();
  std::printf("delayed vs offline: max |mean diff| %.3g, max |cov diff| %.3g; lag %.4f s\n",
              run.max_mean_deviation, run.max_cov_deviation, run.final_lag_s);
  std::printf("fused: GNSS %zu of %zu, baro %zu of %zu, mag %zu of %zu\n", run.gnss.fused, run.gnss.received,
              run.baro.fused, run.baro.received, run.mag.fused, run.mag.received);
  EXPECT_EQ(run.max_mean_deviation, 0.0);
  EXPECT_EQ(run.max_cov_deviation, 0.0);
  EXPECT_EQ(run.gnss.too_late + run.baro.too_late + run.mag.too_late, 0u);
  EXPECT_EQ(run.gnss.overflowed + run.baro.overflowed + run.mag.overflowed, 0u);
  EXPECT_EQ(run.imu_overflows, 0u);
  EXPECT_GT(run.gnss.fused, 290u);  // 5 Hz over 60 s, less the last horizon
  EXPECT_GE(run.final_lag_s, kHorizon - 1e-9);
  EXPECT_LT(run.final_lag_s, kHorizon + 0.004);
}

// GIVEN the same flight
// WHEN the current-time estimate is the output predictor's (the horizon)
//   or the EKF's that fuses every sample when it arrives, as if it were valid then (naive)
// THEN the output predictor's errors are far smaller. Measured RMSE after 10 s: output
//   predictor 0.172 m, 0.054 m/s, 0.75°; naive 276 m, 26 m/s, 24° — fusing 0.2 s old fixes as
//   current puts a 0.2 s delay inside the filter's correction loop, and here it diverged for
//   ~30 s (errors of hundreds of metres; the next test has a latency where it does not).
//   Bounds: position and velocity at most half the naive ones (a divergence, or any bounded
//   naive run that is not far worse, fails loudly either way), and within 0.1 m / 0.1 m/s of
//   the delayed estimate's own 0.157 m / 0.049 m/s — what the predictor adds, IMU dead
//   reckoning over the 0.25 s horizon and its 0.25 s tracking lag, measured 0.015 m /
//   0.005 m/s, so the bound leaves a 6× margin for other seeds and tunings.
// AND the delayed estimate taken as the current one (no output predictor) is worse still
//   than the predictor (0.444 m, 0.282 m/s, 1.46°): the predictor is what brings it to now.
TEST(FusionHorizon, OutputPredictorIsFarBetterThanFusingOnArrival) {
  const HorizonRun& run = in_order_run();
  const Rms naive = run_on_arrival(log60(), arrivals(log60()));
  std::printf("RMSE after 10 s         position    velocity   attitude\n");
  std::printf("  output predictor   %8.3f m %8.3f m/s %8.3f deg  (current time)\n", run.output.pos(),
              run.output.vel(), run.output.att_deg());
  std::printf("  delayed estimate   %8.3f m %8.3f m/s %8.3f deg  (at the delayed time)\n", run.delayed.pos(),
              run.delayed.vel(), run.delayed.att_deg());
  std::printf("  delayed as current %8.3f m %8.3f m/s %8.3f deg\n", run.stale.pos(), run.stale.vel(),
              run.stale.att_deg());
  std::printf("  fused on arrival   %8.3f m %8.3f m/s %8.3f deg  (naive)\n", naive.pos(), naive.vel(),
              naive.att_deg());
  std::printf("output tracking error at corrections: mean %.4f m, max %.4f m\n", run.mean_tracking_m,
              run.max_tracking_m);
  EXPECT_LT(run.output.pos(), 0.5 * naive.pos());
  EXPECT_LT(run.output.vel(), 0.5 * naive.vel());
  EXPECT_LT(run.output.pos(), run.delayed.pos() + 0.1);
  EXPECT_LT(run.output.vel(), run.delayed.vel() + 0.1);
  EXPECT_LT(run.output.att_deg(), naive.att_deg());
  EXPECT_LT(run.output.pos(), run.stale.pos());
  EXPECT_LT(run.output.vel(), run.stale.vel());
}

// GIVEN the flight with GNSS only 0.1 s late, where fusing on arrival does not diverge
// WHEN the same two current-time estimates are compared
// THEN the output predictor is still the better on every axis. Measured RMSE after 10 s:
//   output predictor 0.172 m, 0.054 m/s, 0.75° (the same as at 0.2 s: within the horizon the
//   latency changes nothing); naive 0.231 m, 0.129 m/s, 3.43° — ratios 0.74, 0.42, 0.22.
//   Bounds: 0.9, 0.6 and 0.5 of the naive figures (margins of 20–130% over the measured
//   ratios: the naive error is a lag of speed × latency, sensitive to the trajectory).
TEST(FusionHorizon, OutputPredictorBeatsFusingOnArrivalAtTheSmallerLatency) {
  const FlightLog log = sim::simulate(flight(60.0, false, 0.1));
  const HorizonRun run = run_horizon(log, arrivals(log));
  const Rms naive = run_on_arrival(log, arrivals(log));
  std::printf("GNSS 0.1 s late, RMSE after 10 s   position    velocity   attitude\n");
  std::printf("  output predictor   %8.3f m %8.3f m/s %8.3f deg\n", run.output.pos(), run.output.vel(),
              run.output.att_deg());
  std::printf("  delayed estimate   %8.3f m %8.3f m/s %8.3f deg\n", run.delayed.pos(), run.delayed.vel(),
              run.delayed.att_deg());
  std::printf("  fused on arrival   %8.3f m %8.3f m/s %8.3f deg\n", naive.pos(), naive.vel(),
              naive.att_deg());
  EXPECT_EQ(run.max_mean_deviation, 0.0);
  EXPECT_LT(run.output.pos(), 0.9 * naive.pos());
  EXPECT_LT(run.output.vel(), 0.6 * naive.vel());
  EXPECT_LT(run.output.att_deg(), 0.5 * naive.att_deg());
}

// GIVEN the same flight, every sample's latency drawn anew, uniform in [0, 0.24 s], so samples
// of one stream overtake each other (counted)
// WHEN the horizon runs
// THEN the output and the delayed estimate are bit-identical, every step, to the in-order
//   run's, and still equal the offline filter's: the ring buffers restore the validity order
//   before anything is fused.
TEST(FusionHorizon, OutOfOrderArrivalWithinTheHorizonGivesTheIdenticalResult) {
  const FlightLog& log = log60();
  const std::vector<Arrival> arr = shuffled_arrivals(log, kHorizon - 0.01, 42);
  const int gi = inversions(log, arr, Kind::Gnss), bi = inversions(log, arr, Kind::Baro),
            mi = inversions(log, arr, Kind::Mag);
  std::printf("out-of-order arrivals: GNSS %d, baro %d, mag %d\n", gi, bi, mi);
  EXPECT_GT(gi, 0);  // at 5 Hz a fix overtakes the previous one only if 0.2 s later: rare
  EXPECT_GT(bi, 100);
  EXPECT_GT(mi, 100);
  const HorizonRun run = run_horizon(log, arr);
  const HorizonRun& ref = in_order_run();
  ASSERT_EQ(run.trace.size(), ref.trace.size());
  double max_diff = 0.0;
  for (std::size_t k = 0; k < run.trace.size(); ++k)
    max_diff = std::max(max_diff, (run.trace[k] - ref.trace[k]).cwiseAbs().maxCoeff());
  std::printf("shuffled vs in order: max |diff| %.3g\n", max_diff);
  EXPECT_EQ(max_diff, 0.0);
  EXPECT_EQ(run.max_mean_deviation, 0.0);
  EXPECT_EQ(run.gnss.too_late + run.baro.too_late + run.mag.too_late, 0u);
}

// GIVEN every fourth GNSS fix 0.4 s late, beyond the 0.25 s horizon
// WHEN the horizon runs
// THEN exactly those are dropped as too late and counted, and the estimate is the offline
//   filter's without them (exactly)
// AND a sample older than the delayed time is refused with TooLate.
TEST(FusionHorizon, SamplesArrivingAfterTheHorizonAreDroppedAndCounted) {
  const FlightLog log = sim::simulate(flight(20.0));
  std::vector<Arrival> arr = arrivals(log);
  std::vector<bool> late(log.gnss.size(), false);
  std::size_t expected = 0;
  const double t_end = log.imu.back().t_s;
  for (Arrival& a : arr) {
    if (a.kind != Kind::Gnss || a.index % 4 != 3) continue;
    a.t_s = log.gnss[a.index].t_s + 0.4;
    late[a.index] = true;
    expected += a.t_s <= t_end;
  }
  std::stable_sort(arr.begin(), arr.end(), [](const Arrival& x, const Arrival& y) { return x.t_s < y.t_s; });
  const HorizonRun run = run_horizon(log, arr, late);
  std::printf("too late: GNSS %zu dropped (expected %zu), %zu fused\n", run.gnss.too_late, expected,
              run.gnss.fused);
  EXPECT_EQ(run.gnss.too_late, expected);
  EXPECT_GT(expected, 20u);
  EXPECT_EQ(run.baro.too_late + run.mag.too_late, 0u);
  EXPECT_EQ(run.max_mean_deviation, 0.0);
  EXPECT_EQ(run.max_cov_deviation, 0.0);

  FusionHorizon<InsEkf> h(initialised_ins(log));
  for (std::size_t k = 1; k <= 100; ++k) h.push_imu(log.imu[k]);
  GnssSample g = log.gnss[1];
  g.t_s = h.delayed_time_s();  // valid at the step just taken: too late
  EXPECT_EQ(h.push(g), PushResult::TooLate);
  g.t_s = h.delayed_time_s() + 0.01;
  EXPECT_EQ(h.push(g), PushResult::Buffered);
  EXPECT_EQ(h.counters<GnssSample>().too_late, 1u);
  EXPECT_EQ(h.counters<GnssSample>().received, 2u);
  ImuSample stale = log.imu[50];
  EXPECT_EQ(h.push_imu(stale), Status::InvalidInput);  // the IMU is the clock: no going back
}

// GIVEN buffers too small for the horizon: 16 IMU samples (64 ms at 250 Hz) and 4 per sensor
// WHEN a 10 s flight runs through a 0.25 s horizon
// THEN the estimator steps early rather than lose IMU samples (the lag is 16 samples, the
//   overflows counted), the 100 Hz magnetometer overflows its buffer (counted), and the GNSS,
//   0.2 s late, is all too late for the shortened horizon (counted).
TEST(FusionHorizon, FullBuffersAreCountedNotSilent) {
  const FlightLog log = sim::simulate(flight(10.0));
  FusionHorizon<InsEkf, SampleTypes<GnssSample, BaroSample, MagSample>, 16, 4> h(initialised_ins(log));
  const std::vector<Arrival> arr = arrivals(log);
  std::size_t next = 0;
  for (std::size_t k = 1; k < log.imu.size(); ++k) {
    for (; next < arr.size() && arr[next].t_s <= log.imu[k].t_s + 1e-9; ++next) deliver(h, log, arr[next]);
    h.push_imu(log.imu[k]);
  }
  const SampleCounters& mag = h.counters<MagSample>();
  std::printf(
      "small buffers: %zu IMU overflows, lag %.3f s; mag overflowed %zu of %zu; GNSS too late %zu of %zu\n",
      h.imu_overflows(), h.current_time_s() - h.delayed_time_s(), mag.overflowed, mag.received,
      h.counters<GnssSample>().too_late, h.counters<GnssSample>().received);
  EXPECT_GT(h.imu_overflows(), 2000u);
  EXPECT_NEAR(h.current_time_s() - h.delayed_time_s(), 16 * 0.004, 1e-9);
  EXPECT_GT(mag.overflowed, 0u);
  EXPECT_EQ(mag.received, mag.fused + mag.too_late + mag.overflowed + h.buffered<MagSample>());
  EXPECT_EQ(h.counters<GnssSample>().fused, 0u);
  EXPECT_EQ(h.counters<GnssSample>().too_late, h.counters<GnssSample>().received);
  h.flush();
  EXPECT_EQ(h.imu_buffered(), 0u);
  EXPECT_EQ(h.delayed_time_s(), h.current_time_s());
}

// GIVEN a height sensor (the range finder's readings times the true tilt's cosine, 20 Hz,
// 0.05 s late) and the one fuse(InsEkf&, const HeightSample&) overload at the top of this file
// WHEN the horizon is declared with HeightSample in its list
// THEN the height samples are fused through that overload at the delayed time.
TEST(FusionHorizon, ANewSampleTypeIsOneOverload) {
  const FlightLog log = sim::simulate(flight(10.0, true));
  ASSERT_GT(log.range.size(), 100u);
  FusionHorizon<InsEkf, SampleTypes<GnssSample, BaroSample, MagSample, HeightSample>> h(initialised_ins(log));
  auto height = [&](const RangeSample& r) {
    std::size_t t = 0;
    while (t + 1 < log.truth.size() && log.truth[t].t_s < r.t_s) ++t;
    return HeightSample{r.t_s, r.t_received_s, r.range_m * log.truth[t].q_nb.toRotationMatrix()(2, 2)};
  };
  const std::vector<Arrival> arr = arrivals(log);
  std::size_t next = 0;
  for (std::size_t k = 1; k < log.imu.size(); ++k) {
    for (; next < arr.size() && arr[next].t_s <= log.imu[k].t_s + 1e-9; ++next) {
      if (arr[next].kind == Kind::Range) {
        EXPECT_EQ(h.push(height(log.range[arr[next].index])), PushResult::Buffered);
      } else {
        deliver(h, log, arr[next]);
      }
    }
    h.push_imu(log.imu[k]);
  }
  const SampleCounters& c = h.counters<HeightSample>();
  std::printf("height samples: %zu received, %zu fused\n", c.received, c.fused);
  EXPECT_EQ(c.fused + h.buffered<HeightSample>(), c.received);
  EXPECT_GT(c.fused, 100u);
}

// GIVEN a horizon warmed up for 3 s (the gates cache their chi-square quantiles on first use)
// WHEN the remaining 7 s of arrivals and IMU samples are pushed
// THEN neither operator new nor Eigen allocated (the counters prove they see allocations in
// tests/filters/test_no_allocation.cpp; here a direct call of the allocation function checks
// the replacement is in effect in this binary too).
TEST(FusionHorizon, PushAndUpdateDoNotAllocate) {
  const FlightLog log = sim::simulate(flight(10.0));
  const std::vector<Arrival> arr = arrivals(log);
  static FusionHorizon<InsEkf> h(initialised_ins(log));  // ~40 kB: static, not on the stack
  std::size_t next = 0, k = 1;
  auto step = [&] {
    for (; next < arr.size() && arr[next].t_s <= log.imu[k].t_s + 1e-9; ++next) deliver(h, log, arr[next]);
    h.push_imu(log.imu[k]);
    ++k;
  };
  while (log.imu[k].t_s < 3.0) step();
  const long before = test::allocations();
  Eigen::internal::set_is_malloc_allowed(false);
  while (k < log.imu.size()) step();
  Eigen::internal::set_is_malloc_allowed(true);
  const long during = test::allocations() - before;
  ::operator delete(::operator new(16));
  EXPECT_EQ(test::allocations() - before, during + 1);
  EXPECT_EQ(during, 0);
  EXPECT_GT(h.counters<GnssSample>().fused, 30u);
  std::printf("sizeof(FusionHorizon<InsEkf>) = %zu bytes\n", sizeof(h));
}

}  // namespace test_fusion_horizon
}  // namespace uavkf::nav
