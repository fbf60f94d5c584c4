#pragma once
// The fusion time horizon of PX4 EKF2 (src/modules/ekf2/EKF/estimator_interface.cpp,
// ekf.cpp; Riseborough's ECL EKF): for real-time use, where aiding samples arrive late —
// GNSS ~0.1–0.2 s after its time of validity — and possibly out of order.
//
//   push_imu(imu)  current time. The sample goes into the IMU ring buffer and into the
//                  output predictor (output_predictor.hpp), which propagates p, v, q to now.
//                  Every buffered IMU sample at least horizon_s old is then taken out: the
//                  estimator predicts with it (the delayed time t_d is its t_s), fuses every
//                  buffered aiding sample valid at or before t_d, and the output predictor is
//                  corrected towards the estimator's state at t_d.
//   push(sample)   any aiding sample type of the list: inserted in its own ring buffer by
//                  time of validity (t_s), so out-of-order arrival is put right. A sample
//                  valid at or before an IMU step the estimator has already taken arrived too
//                  late: dropped and counted. A full buffer drops its oldest sample: counted.
//
// So every sample with t_s in (t_{k−1}, t_k] is fused right after the estimator's prediction
// with IMU sample k, samples of the list's first type first, each type in time order — the
// order of the offline runner that fuses by validity time (tests/nav/test_ins_ekf.cpp; `offline` in
// test_fusion_horizon.cpp), so the delayed estimate is that runner's, operation for operation, whenever every
// sample arrives within horizon_s of its validity. The horizon must therefore be at least the largest latency
// (PX4 sizes its buffers from the largest EKF2_*_DELAY). Unlike PX4, which keeps one sample per sensor per
// delayed step and runs the filter at a down-sampled rate, this fuses every buffered sample and predicts with
// every IMU sample.
//
// Fusion goes through a Fuser: `fuser(estimator, sample)`. The default, AdlFuser, calls
// `fuse(estimator, sample)` found by argument-dependent lookup; this header supplies it for
// every estimator with `fuse(sample)`: the INS's registered sources (GNSS, baro,
// magnetometer, range finder, optical flow, ...). A sample type the estimator does not take
// is one more overload in the estimator's namespace (UWB, whose samples need the anchors):
//     namespace uavkf::nav {
//     AidingReport<1> fuse(InsEkf& e, const UwbSample& r) { return e.fuse(UwbAnchoredRange{r,
//     anchor(r.anchor)}); }
//     }
//     FusionHorizon<InsEkf, SampleTypes<GnssSample, BaroSample, MagSample, UwbSample>> h{ins};
// Fixed size: every buffer is a std::array inside the object; push and push_imu do no heap
// allocation (tests/nav/test_fusion_horizon.cpp counts).
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <tuple>
#include <type_traits>
#include <utility>

#include "uavkf/core/ring_buffer.hpp"
#include "uavkf/core/status.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/state_layout.hpp"
#include "uavkf/nav/output_predictor.hpp"

namespace uavkf::nav {

/// The estimator a horizon wraps: an IMU-driven INS whose belief's mean is the INS state.
template <class E>
concept DelayedInsEstimator = requires(E& e, const E& ce, const ImuSample& imu) {
  { e.predict(imu) } -> std::same_as<Status>;
  requires InsStateLayout<std::remove_cvref_t<decltype(ce.belief().mean)>>;
};

/// An aiding sample: a time of validity and an arrival time, seconds.
template <class S>
concept TimedSample = requires(const S& s) {
  { s.t_s } -> std::convertible_to<double>;
  { s.t_received_s } -> std::convertible_to<double>;
};

// The default fusion: the estimator's own fuse(sample) — InsFilter's goes to the aiding source
// that takes the sample's type (nav/ins/ins_filter.hpp), so every registered source is
// buffered without an overload of its own. (Drag is not buffered: it comes with the IMU,
// which the horizon delays already.)
template <class E, class S>
requires requires(E& e, const S& s) { e.fuse(s); }
auto fuse(E& e, const S& s) { return e.fuse(s); }

/// The default Fuser: `fuse(estimator, sample)`, overloads found by argument-dependent lookup
/// (declare them in the estimator's or the sample's namespace).
struct AdlFuser {
  template <class E, class S>
  auto operator()(E& e, const S& s) const -> decltype(fuse(e, s)) {
    return fuse(e, s);
  }
};

/// The aiding sample types a horizon buffers, in the order it fuses them within one IMU step.
template <TimedSample... S>
struct SampleTypes {};

struct FusionHorizonParams {
  /// s; how far the estimator runs behind the newest IMU sample: at least the largest
  /// sensor latency. The IMU buffer must hold horizon_s / Δt_imu + 1 samples; with fewer the
  /// estimator steps early (the horizon shortens) and imu_overflows() counts it.
  double horizon_s = 0.25;
  OutputPredictorParams output;
};

/// Per sample type. received = fused + too_late + overflowed + invalid + still buffered.
struct SampleCounters {
  std::size_t received = 0;
  std::size_t fused = 0;
  std::size_t too_late = 0;    ///< valid at or before an IMU step already taken: dropped
  std::size_t overflowed = 0;  ///< dropped from (or not admitted to) a full buffer
  std::size_t invalid = 0;     ///< non-finite time of validity
};

enum class PushResult : std::uint8_t {
  Buffered,               ///< waits for its IMU step
  BufferedDroppedOldest,  ///< buffer full: its oldest sample was dropped (overflow)
  DroppedOverflow,        ///< buffer full and this sample older than all in it: dropped (overflow)
  TooLate,                ///< valid before the delayed horizon: dropped
  InvalidInput,           ///< non-finite t_s
};

namespace detail {
template <class T, class... S>
constexpr std::size_t type_index() {
  constexpr bool match[] = {std::is_same_v<T, S>...};
  for (std::size_t i = 0; i < sizeof...(S); ++i)
    if (match[i]) return i;
  return sizeof...(S);
}
template <class T, class... S>
constexpr std::size_t type_count() {
  return (std::size_t{std::is_same_v<T, S>} + ...);
}
}  // namespace detail

template <class Estimator, class Samples = SampleTypes<GnssSample, BaroSample, MagSample>,
          std::size_t kImuCapacity = 128, std::size_t kSampleCapacity = 32, class Fuser = AdlFuser>
class FusionHorizon;

template <class Estimator, class... S, std::size_t kImuCapacity, std::size_t kSampleCapacity, class Fuser>
class FusionHorizon<Estimator, SampleTypes<S...>, kImuCapacity, kSampleCapacity, Fuser> {
  static_assert(DelayedInsEstimator<Estimator>,
                "the estimator needs Status predict(const ImuSample&) and belief().mean");
  static_assert(((detail::type_count<S, S...>() == 1) && ...), "each sample type once in SampleTypes");
  static_assert((std::invocable<Fuser&, Estimator&, const S&> && ...),
                "the fuser cannot fuse one of the sample types: declare fuse(Estimator&, const Sample&)");

 public:
  static constexpr std::size_t kSampleTypes = sizeof...(S);
  template <class T>
  static constexpr std::size_t kIndex = detail::type_index<T, S...>();

  /// `estimator` initialised at the time of the IMU sample before the first one pushed.
  /// Throws std::invalid_argument for a negative or non-finite horizon (configuration).
  explicit FusionHorizon(Estimator estimator, FusionHorizonParams p = {}, Fuser fuser = {})
      : est_(std::move(estimator)), fuser_(std::move(fuser)), p_(p), output_(p.output) {
    if (!(p.horizon_s >= 0.0) || !std::isfinite(p.horizon_s))
      throw std::invalid_argument("FusionHorizonParams.horizon_s: must be finite and >= 0");
    output_.align(-std::numeric_limits<double>::infinity(), est_.belief().mean);
  }

  /// The IMU sample of the current time (strictly after the previous one). InvalidInput
  /// (nothing changed) for a time that does not advance, dt ≤ 0 or non-finite deltas.
  Status push_imu(const ImuSample& imu) {
    if (!(imu.t_s > t_now_) || !std::isfinite(imu.t_s) || !(imu.dt_s > 0.0) ||
        !imu.delta_angle_rad.allFinite() || !imu.delta_velocity_mps.allFinite())
      return Status::InvalidInput;
    if (imu_.full()) {  // the horizon does not fit: step now rather than lose an IMU sample
      step_delayed();
      ++imu_overflows_;
    }
    output_.propagate(imu);
    imu_.push(imu);
    t_now_ = imu.t_s;
    while (!imu_.empty() && imu_.oldest().t_s <= t_now_ - p_.horizon_s + kTimeEpsilon) step_delayed();
    return Status::Accepted;
  }

  /// An aiding sample, in any arrival order.
  template <class T>
  requires(std::same_as<T, S> || ...) PushResult push(const T& sample) {
    SampleCounters& c = counters_[kIndex<T>];
    ++c.received;
    if (!std::isfinite(sample.t_s)) {
      ++c.invalid;
      return PushResult::InvalidInput;
    }
    if (sample.t_s <= t_delayed_ + kTimeEpsilon) {
      ++c.too_late;
      return PushResult::TooLate;
    }
    switch (std::get<kIndex<T>>(samples_).insert_sorted(sample)) {
      case RingInsert::Inserted:
        return PushResult::Buffered;
      case RingInsert::DroppedOldest:
        ++c.overflowed;
        return PushResult::BufferedDroppedOldest;
      case RingInsert::DroppedNew:
        break;
    }
    ++c.overflowed;
    return PushResult::DroppedOverflow;
  }

  /// Steps the estimator through every buffered IMU sample (end of a log): the delayed time
  /// catches up with the current one.
  void flush() {
    while (!imu_.empty()) step_delayed();
  }

  /// The navigation solution at the current time (the output predictor).
  const NavOutput& output() const { return output_.output(); }
  const OutputTracking& output_tracking() const { return output_.tracking(); }
  /// The estimator, at the delayed time.
  const Estimator& estimator() const { return est_; }
  Estimator& estimator() { return est_; }
  const Fuser& fuser() const { return fuser_; }
  Fuser& fuser() { return fuser_; }

  double current_time_s() const { return t_now_; }      ///< the newest IMU sample's (−∞ before one)
  double delayed_time_s() const { return t_delayed_; }  ///< the estimator's (−∞ before its first step)
  Status last_predict() const { return last_predict_; }
  template <class T>
  const SampleCounters& counters() const {
    return counters_[kIndex<T>];
  }
  template <class T>
  std::size_t buffered() const {
    return std::get<kIndex<T>>(samples_).size();
  }
  std::size_t imu_buffered() const { return imu_.size(); }
  std::size_t imu_overflows() const {
    return imu_overflows_;
  }  ///< delayed steps taken early for a full IMU buffer
  const FusionHorizonParams& params() const { return p_; }

  /// Re-aligns the output predictor with the estimator (after a reset or re-initialisation).
  void align_output() { output_.align(t_delayed_, est_.belief().mean); }

 private:
  /// Sample and IMU times equal to this tolerance are the same instant (sums of dt).
  static constexpr double kTimeEpsilon = 1e-9;

  void step_delayed() {
    const ImuSample imu = imu_.oldest();
    imu_.pop_oldest();
    last_predict_ = est_.predict(imu);
    t_delayed_ = imu.t_s;
    fuse_due(std::index_sequence_for<S...>{});
    output_.correct(t_delayed_, imu.dt_s, est_.belief().mean);
  }

  template <std::size_t... I>
  void fuse_due(std::index_sequence<I...>) {
    (fuse_buffer<I>(), ...);
  }

  template <std::size_t I>
  void fuse_buffer() {
    auto& buffer = std::get<I>(samples_);
    while (!buffer.empty() && buffer.oldest().t_s <= t_delayed_ + kTimeEpsilon) {
      fuser_(est_, buffer.oldest());
      buffer.pop_oldest();
      ++counters_[I].fused;
    }
  }

  Estimator est_;
  Fuser fuser_;
  FusionHorizonParams p_;
  RingBuffer<ImuSample, kImuCapacity> imu_;
  std::tuple<RingBuffer<S, kSampleCapacity>...> samples_;
  std::array<SampleCounters, sizeof...(S)> counters_{};
  OutputPredictor<kImuCapacity + 2> output_;
  double t_now_ = -std::numeric_limits<double>::infinity();
  double t_delayed_ = -std::numeric_limits<double>::infinity();
  std::size_t imu_overflows_ = 0;
  Status last_predict_ = Status::Accepted;
};

}  // namespace uavkf::nav
