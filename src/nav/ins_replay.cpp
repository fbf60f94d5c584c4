#include "uavkf/nav/ins_replay.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>

#include "uavkf/nav/ins_smoother.hpp"

namespace uavkf::nav {
namespace {

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double rms(const std::vector<double>& squares) {
  if (squares.empty()) return NAN;
  return std::sqrt(std::accumulate(squares.begin(), squares.end(), 0.0) /
                   static_cast<double>(squares.size()));
}

// Zero horizontal velocity, for the unaided phases (see the header).
using ZeroHorizontalVelocity = LeadingRows<ZeroVelocity, 2>;

// Whether a row of a report has an innovation (fused or gated out, with a σ: the range
// finder's ground reference has none).
template <int M>
bool has_innovation(const AidingReport<M>& r, int i) {
  return (r.row_status[i] == Status::Accepted || r.row_status[i] == Status::GatedOut) &&
         r.innovation_sigma(i) > 0.0;
}

template <int M>
void record(InnovationStats& s, const AidingReport<M>& r, double t_s, bool keep_series) {
  static_assert(M <= 3, "NormalisedInnovation holds three rows");
  ++s.samples;
  s.rows = M;
  if (r.status == Status::Accepted) ++s.accepted;
  if (r.status == Status::GatedOut) ++s.rejected;
  NormalisedInnovation n{t_s};
  for (int i = 0; i < M; ++i) {
    if (!has_innovation(r, i)) continue;
    if (std::isfinite(r.test_ratio(i))) s.test_ratios.push_back(r.test_ratio(i));
    s.innovation_sq.push_back(r.innovation(i) * r.innovation(i));
    s.normalised_sq.push_back(r.innovation(i) * r.innovation(i) /
                              (r.innovation_sigma(i) * r.innovation_sigma(i)));
    n.rows(i) = r.innovation(i) / r.innovation_sigma(i);
  }
  if (keep_series && n.rows.head<M>().array().isFinite().any()) s.series.push_back(n);
}

template <int M>
constexpr int rows_of(const AidingReport<M>&) {
  return M;
}

// The online fault handling of the replay's channels (InsReplayOptions::fault_exclusion): one
// guard per channel (indexed as InsReplayResult::sensors), made on the channel's first report;
// before a sample, each channel's rows of its source's policies are set from its guard; after
// it, its normalised innovations go to the guard.
class ChannelGuards {
 public:
  ChannelGuards(const fdi::AidExclusionOptions& o, std::size_t channels) : o_(o), guards_(channels) {}

  // Channel c of a source occupies its rows [offset, offset + M) of the source's policies,
  // the channels in the order of its report's channels().
  template <class A>
  void apply(A& source, std::size_t first_channel) const {
    int offset = 0;
    std::size_t c = first_channel;
    std::apply(
        [&](const auto&... channel) {
          ((set_rows(source, offset, rows_of(channel), guards_[c] ? guards_[c]->guard.faulty() : false),
            offset += rows_of(channel), ++c),
           ...);
        },
        typename A::Report{}.channels());
  }

  template <class Report>
  void add(const Report& r, std::size_t first_channel, double rate_hz, double t_s,
           const std::vector<InnovationStats>& names, std::vector<FaultInterval>& intervals) {
    std::size_t c = first_channel;
    std::apply(
        [&](const auto&... channel) { (add_channel(channel, c++, rate_hz, t_s, names, intervals), ...); },
        r.channels());
  }

 private:
  struct Slot {
    fdi::AidChannelGuard guard;
    std::size_t open = 0;  // its interval in InsReplayResult::fault_intervals, while faulty
  };

  template <class A>
  void set_rows(A& source, int offset, int rows, bool faulty) const {
    const RowFaultOverride o = !faulty                                      ? RowFaultOverride::None
                               : o_.response == fdi::FaultResponse::Exclude ? RowFaultOverride::Excluded
                                                                            : RowFaultOverride::NoiseScaled;
    for (int i = offset; i < offset + rows && i < static_cast<int>(source.policy.size()); ++i)
      source.policy[static_cast<std::size_t>(i)].set_fault_override(o);
  }

  template <int M>
  void add_channel(const AidingReport<M>& r, std::size_t c, double rate_hz, double t_s,
                   const std::vector<InnovationStats>& names, std::vector<FaultInterval>& intervals) {
    std::array<double, M> x;
    bool any = false;
    for (int i = 0; i < M; ++i) {
      x[i] = has_innovation(r, i) ? r.innovation(i) / r.innovation_sigma(i) : NAN;
      any = any || std::isfinite(x[i]);
    }
    if (!any || !std::isfinite(rate_hz)) return;  // a stream of one sample has no rate: not guarded
    if (!guards_[c]) {
      try {
        guards_[c].emplace(Slot{fdi::AidChannelGuard(M, rate_hz, o_)});
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("replay: fault exclusion on '" + names[c].sensor + "' at " +
                                    std::to_string(rate_hz) + " Hz: " + e.what());
      }
    }
    Slot& s = *guards_[c];
    const int before = s.guard.alarms();
    const fdi::GuardEvent e = s.guard.add(t_s, x);
    if (e == fdi::GuardEvent::Faulty) {
      s.open = intervals.size();
      intervals.push_back({.channel = names[c].sensor, .start_s = t_s});
    }
    if (s.guard.faulty() || e == fdi::GuardEvent::Readmitted)
      intervals[s.open].alarms += s.guard.alarms() - before;
    if (e == fdi::GuardEvent::Readmitted) intervals[s.open].end_s = t_s;
  }

  fdi::AidExclusionOptions o_;
  std::vector<std::optional<Slot>> guards_;
};

// A stream's mean rate over the log (the guards' thresholds); NaN with fewer than two samples.
template <class Sample>
double mean_rate_hz(const std::vector<Sample>& stream) {
  if (stream.size() < 2 || !(stream.back().t_s > stream.front().t_s)) return NAN;
  return static_cast<double>(stream.size() - 1) / (stream.back().t_s - stream.front().t_s);
}

bool in_outage(const std::vector<TimeWindow>& outages, double t) {
  return std::any_of(outages.begin(), outages.end(),
                     [&](const TimeWindow& w) { return t >= w.start_s && t < w.end_s; });
}

// The smoothed track into result.smoothed_*: the covariances with `covariance` (the smoother
// kept them), the wind with the 24-state INS.
template <InsStateLayout S>
void smoothed_track(const InsRtsSmoother<S>& smoother, bool covariance, InsReplayResult& result) {
  std::vector<SmoothedEpoch<S>> epochs;
  if (smoother.smooth(epochs) != Status::Accepted)
    throw std::runtime_error(
        "replay: the RTS smoother failed (a predicted covariance not positive definite)");
  result.smoothed_track.reserve(epochs.size());
  if (covariance) result.smoothed_cov_pva.reserve(epochs.size());
  if constexpr (kHasMagWind<S>) result.smoothed_wind_ne.reserve(epochs.size());
  for (const SmoothedEpoch<S>& e : epochs) {
    const S& x = e.belief.mean;
    result.smoothed_track.push_back(
        {e.t_s, x.template get<kPos>(), x.template get<kVel>(), x.template get<kAtt>()});
    if (covariance) result.smoothed_cov_pva.push_back(e.belief.cov.template topLeftCorner<9, 9>());
    if constexpr (kHasMagWind<S>) result.smoothed_wind_ne.push_back(x.template get<kWind>());
  }
}

// Fuses every sample of `stream` valid up to t through `fuse`, in order; a sample whose time
// is not finite goes to `fuse` too (which skips it), not left to stop the stream.
template <class Sample, class Fuse>
void fuse_until(const std::vector<Sample>& stream, std::size_t& next, double t, Fuse&& fuse) {
  for (; next < stream.size() && !(stream[next].t_s > t + 1e-9); ++next) fuse(stream[next]);
}

// Whether every value of a sample the replay reads is finite (NonFiniteSamples says which);
// the count of its stream's non-finite samples.
bool finite(const ImuSample& s) {
  return std::isfinite(s.t_s) && s.delta_angle_rad.allFinite() && s.delta_velocity_mps.allFinite();
}
bool finite(const GnssSample& s) {  // the vertical accuracy only where the height is fused: see replay_with
  return std::isfinite(s.t_s) && s.p_n.allFinite() && s.v_n.allFinite() &&
         std::isfinite(s.horizontal_accuracy_m) && std::isfinite(s.speed_accuracy_mps);
}
bool finite(const BaroSample& s) { return std::isfinite(s.t_s) && std::isfinite(s.altitude_m); }
bool finite(const MagSample& s) { return std::isfinite(s.t_s) && s.field_b_gauss.allFinite(); }
bool finite(const RangeSample& s) { return std::isfinite(s.t_s) && std::isfinite(s.range_m); }
bool finite(const FlowSample& s) {
  return std::isfinite(s.t_s) && std::isfinite(s.dt_s) && s.flow_rad.allFinite() && std::isfinite(s.quality);
}
bool finite(const UwbSample& s) { return std::isfinite(s.t_s) && std::isfinite(s.range_m); }

int& non_finite_count(NonFiniteSamples& n, const GnssSample&) { return n.gnss; }
int& non_finite_count(NonFiniteSamples& n, const BaroSample&) { return n.baro; }
int& non_finite_count(NonFiniteSamples& n, const MagSample&) { return n.mag; }
int& non_finite_count(NonFiniteSamples& n, const RangeSample&) { return n.range; }
int& non_finite_count(NonFiniteSamples& n, const FlowSample&) { return n.flow; }
int& non_finite_count(NonFiniteSamples& n, const UwbSample&) { return n.uwb; }

// The first sample of a stream with finite values; nullptr: none.
template <class Sample>
const Sample* first_finite(const std::vector<Sample>& stream) {
  const auto it = std::find_if(stream.begin(), stream.end(), [](const Sample& s) { return finite(s); });
  return it == stream.end() ? nullptr : &*it;
}

// The IMU's intervals (InsReplayOptions::max_imu_interval_s): a finite sample is integrated
// when its own interval dt_s and its step from the finite sample before it (integrated or
// not) are both in (0, max]; else it is a gap, counted.
class ImuIntervals {
 public:
  ImuIntervals(double max_s, ImuGaps& gaps) : max_s_(max_s), gaps_(gaps) {}

  bool integrable(const ImuSample& s) {
    const double step = s.t_s - previous_s_;  // NaN for the first sample: no step to check
    const bool first = std::isnan(previous_s_);
    previous_s_ = s.t_s;
    if (valid(s.dt_s) && (first || valid(step))) return true;
    ++gaps_.count;
    if (step > 0.0) gaps_.seconds += step;
    for (const double refused : {s.dt_s, step})
      if (std::isfinite(refused) && refused > max_s_) gaps_.longest_s = std::max(gaps_.longest_s, refused);
    if (std::isnan(gaps_.first_s)) gaps_.first_s = s.t_s;
    return false;
  }

 private:
  bool valid(double interval_s) const { return interval_s > 0.0 && interval_s <= max_s_; }

  double max_s_;
  ImuGaps& gaps_;
  double previous_s_ = NAN;
};

}  // namespace

double InnovationStats::test_ratio_median() const { return median(test_ratios); }
double InnovationStats::test_ratio_max() const {
  return test_ratios.empty() ? NAN : *std::max_element(test_ratios.begin(), test_ratios.end());
}
double InnovationStats::fraction_test_ratio_below_1() const {
  if (test_ratios.empty()) return NAN;
  return static_cast<double>(
             std::count_if(test_ratios.begin(), test_ratios.end(), [](double r) { return r < 1.0; })) /
         static_cast<double>(test_ratios.size());
}
double InnovationStats::normalised_innovation_rms() const { return rms(normalised_sq); }
double InnovationStats::innovation_rms() const { return rms(innovation_sq); }

const InnovationStats* InsReplayResult::find(const std::string& sensor) const {
  for (const InnovationStats& s : sensors)
    if (s.sensor == sensor) return &s;
  return nullptr;
}

namespace {

// The options that leave a sensor's stream out.
template <class A>
bool stream_used(const InsReplayOptions& o) {
  if constexpr (std::is_same_v<A, RangeAid>)
    return o.use_range;
  else if constexpr (std::is_same_v<A, FlowAid>)
    return o.use_flow;
  else if constexpr (std::is_same_v<A, MagHeadingAid> || std::is_same_v<A, MagFieldAid>)
    return o.use_mag;
  else
    return true;
}

// A sample's reports into the statistics of its source's channels (consecutive from `first`);
// a channel not used (OutsideValidity: beyond a sensor's limits) is not counted.
template <class Report>
void record_channels(InnovationStats* first, const Report& r, double t_s, bool keep_series) {
  std::apply(
      [&](const auto&... channel) {
        InnovationStats* s = first;
        ((channel.status != Status::OutsideValidity ? record(*s, channel, t_s, keep_series) : void(), ++s),
         ...);
      },
      r.channels());
}

template <class Ins>
InsReplayResult replay_with(const FlightLog& log, const InsReplayOptions& o) {
  constexpr bool kMagWind = kHasMagWind<typename Ins::State>;
  InsReplayResult result;
  InsAids{}.for_each([&](const auto& a) {
    for (const char* name : a.kChannels) result.sensors.push_back({.sensor = name});
  });
  // The statistics of a source's first channel.
  auto stats_of = [&]<class A>() {
    return &*std::find_if(result.sensors.begin(), result.sensors.end(),
                          [](const InnovationStats& s) { return s.sensor == A::kChannels[0]; });
  };
  for (const TimeWindow& w : o.gnss_outages) result.outage_returns.push_back({w});
  Ins ins(o.ins, o.aids);
  ImuIntervals intervals(o.max_imu_interval_s, result.imu_gaps);
  // The filter starts on the first IMU sample with finite values and a valid interval.
  std::size_t k0 = 0;
  for (; k0 < log.imu.size(); ++k0) {
    if (!finite(log.imu[k0]))
      ++result.non_finite.imu;
    else if (intervals.integrable(log.imu[k0]))
      break;
  }
  if (k0 == log.imu.size())
    throw std::invalid_argument("replay: no IMU sample to start the filter on: of the log's " +
                                std::to_string(log.imu.size()) + ", " +
                                std::to_string(result.non_finite.imu) + " have non-finite values and " +
                                std::to_string(result.imu_gaps.count) +
                                " an interval (dt_s, or the step from the sample before) not in (0, " +
                                std::to_string(o.max_imu_interval_s) + "] s");
  const ImuSample& imu0 = log.imu[k0];
  // Heading from the first finite magnetometer reading. Unknown position until a fix: the
  // origin with a wide σ; the barometer's first finite reading is its bias (its height is
  // relative to wherever it was zeroed). The non-finite readings skipped are counted when the
  // replay reaches them.
  const MagSample* m0 = o.use_mag ? first_finite(log.mag) : nullptr;
  const Vec<3>* mag0 = m0 ? &m0->field_b_gauss : nullptr;
  const BaroSample* b0 = first_finite(log.baro);
  const double baro0 = b0 ? b0->altitude_m : 0.0;
  if (ins.initialise(imu0, mag0, Vec<3>::Zero(), 1000.0, baro0) != Status::Accepted) {
    const Vec<3> f_b = imu0.delta_velocity_mps / imu0.dt_s;
    if (!(f_b.norm() > 1e-9))
      throw std::invalid_argument("replay: the first usable IMU sample (t = " + std::to_string(imu0.t_s) +
                                  " s) reads no specific force: it cannot level the filter");
    if (mag0)
      throw std::invalid_argument("replay: the first finite magnetometer reading (t = " +
                                  std::to_string(m0->t_s) + " s, |m| = " + std::to_string(mag0->norm()) +
                                  " gauss) is zero or parallel to the specific force of the first usable "
                                  "IMU sample (t = " +
                                  std::to_string(imu0.t_s) + " s): it cannot head the filter");
    throw std::invalid_argument("replay: the filter refused its initial belief at the IMU sample at t = " +
                                std::to_string(imu0.t_s) + " s");
  }
  std::optional<InsRtsSmoother<typename Ins::State>> smoother;
  if (o.smooth) {
    smoother.emplace(o.ins.gravity_mps2, o.track_covariance);
    smoother->start(ins.belief(), imu0.t_s);
  }
  double imu_t_s = imu0.t_s;  // the IMU sample being processed
  const Mat<2, 2> R_unaided =
      Mat<2, 2>::Identity() * o.unaided_velocity_sigma_mps * o.unaided_velocity_sigma_mps;
  RestDetector rest(o.rest);
  std::array<std::size_t, std::tuple_size_v<decltype(ins.sources().sources)>>
      next{};  // per source: its stream's next sample
  double last_horizontal_aiding_s = -1e300, last_unaided_s = -1e300;
  std::optional<RangeSample> last_range;
  const double start_down_m = ins.belief().mean.template get<kPos>().z();
  std::optional<ChannelGuards> guards;
  if (o.fault_exclusion) guards.emplace(*o.fault_exclusion, result.sensors.size());
  ImuSample drag_sum{};  // the IMU summed over one drag interval
  drag_sum.delta_velocity_mps.setZero();
  // The replay's own use of GNSS: placeholder and cut-out fixes left out, the first fix sets
  // the position (and only that), the first after an outage measures the drift. True: fuse it.
  auto gnss_fix_to_fuse = [&](const GnssSample& fix) {
    if (!(fix.horizontal_accuracy_m <= o.gnss_max_horizontal_accuracy_m) || !fix.p_n.allFinite())
      return false;
    if (in_outage(o.gnss_outages, fix.t_s)) return false;
    if (result.gnss_position_reset_s < 0.0) {
      // A fix whose accuracy cannot place the position (σ = 0) waits for the next one.
      if (ins.reset_position(fix.p_n, 3.0 * fix.horizontal_accuracy_m,
                             ins.template source<GnssAid>().params.height) != Status::Accepted)
        return false;
      result.gnss_position_reset_s = fix.t_s;
      if (smoother) smoother->restart(ins.belief(), imu_t_s);
      return false;
    }
    for (OutageReturn& r : result.outage_returns)
      if (std::isnan(r.fix_s) && fix.t_s >= r.outage.end_s) {
        r.fix_s = fix.t_s;
        r.horizontal_innovation_m =
            (fix.p_n - ins.belief().mean.template get<kPos>()).template head<2>().norm();
      }
    return true;
  };
  result.track.reserve(log.imu.size() - k0 - 1);
  if (o.track_covariance) result.track_cov_pva.reserve(log.imu.size() - k0 - 1);
  if constexpr (kMagWind) result.track_wind_ne.reserve(log.imu.size() - k0 - 1);
  for (std::size_t k = k0 + 1; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    if (!finite(s)) {
      ++result.non_finite.imu;
      continue;
    }
    if (!intervals.integrable(s) || ins.predict(s) != Status::Accepted) continue;
    imu_t_s = s.t_s;
    if (smoother) smoother->predicted(s, ins.belief());
    // Every source that reads a stream of the log, in the filter's order.
    std::size_t source = 0;
    ins.sources().for_each([&]<class A>(A& aid) {
      std::size_t& cursor = next[source++];
      if constexpr (requires { A::kStream; }) {
        if (!stream_used<A>(o)) return;
        InnovationStats* stats = stats_of.template operator()<A>();
        const auto first_channel = static_cast<std::size_t>(stats - result.sensors.data());
        fuse_until(log.*A::kStream, cursor, s.t_s, [&](const auto& x) {
          using Sample = std::remove_cvref_t<decltype(x)>;
          bool usable = finite(x);
          // The source's test outside the sample's: a condition still dependent on the sample
          // keeps aid.params.height in every source's instantiation (clang rejects it).
          if constexpr (std::is_same_v<A, GnssAid>)
            if constexpr (std::is_same_v<Sample, GnssSample>)
              usable = usable && (!aid.params.height || std::isfinite(x.vertical_accuracy_m));
          if (!usable) {
            ++non_finite_count(result.non_finite, x);
            return;
          }
          if constexpr (std::is_same_v<Sample, GnssSample>)
            if (!gnss_fix_to_fuse(x)) return;
          if constexpr (std::is_same_v<Sample, RangeSample>) last_range = x;
          const auto input = [&] {
            if constexpr (requires { A::input(log, x); })
              return A::input(log, x);
            else
              return std::optional<Sample>(x);
          }();
          if (!input) return;
          if (guards) guards->apply(aid, first_channel);
          const auto r = ins.fuse(*input);
          record_channels(stats, r, x.t_s, o.record_innovations);
          if constexpr (std::is_same_v<Sample, GnssSample>)
            if (result.first_gnss_fix_s < 0.0 && r.position.status == Status::Accepted)
              result.first_gnss_fix_s = x.t_s;
          if (guards) {
            guards->add(r, first_channel, mean_rate_hz(log.*A::kStream), x.t_s, result.sensors,
                        result.fault_intervals);
          }
          if constexpr (requires { A::aids_horizontal_velocity(r); })
            if (A::aids_horizontal_velocity(r)) last_horizontal_aiding_s = x.t_s;
        });
      }
    });
    const bool still =
        rest.update(Vec<3>(s.delta_angle_rad / s.dt_s), Vec<3>(s.delta_velocity_mps / s.dt_s), s.dt_s);
    const bool on_ground =
        last_range && s.t_s - last_range->t_s < 0.5 && last_range->range_m < o.on_ground_range_m;
    if constexpr (Ins::template kHas<DragAid>) {
      drag_sum.dt_s += s.dt_s;
      drag_sum.delta_velocity_mps += s.delta_velocity_mps;
      if (drag_sum.dt_s >= o.drag_interval_s) {
        // Airborne: the range finder says so when there is one, else the height estimate
        // is 1 m above where the replay began.
        const bool ranged = last_range && s.t_s - last_range->t_s < 0.5;
        const double climbed_m = start_down_m - ins.belief().mean.template get<kPos>().z();
        const bool airborne = ranged ? !on_ground : climbed_m > o.airborne_height_m;
        if (!still && airborne)
          record_channels(stats_of.template operator()<DragAid>(), ins.fuse(DragSample{drag_sum}), s.t_s,
                          o.record_innovations);
        drag_sum.dt_s = 0.0;
        drag_sum.delta_velocity_mps.setZero();
      }
    }
    if (o.zero_velocity_at_rest && still && on_ground) {
      record_channels(stats_of.template operator()<ZeroVelocityAid>(), ins.fuse(ZeroVelocityTag{}), s.t_s,
                      o.record_innovations);
      last_horizontal_aiding_s = s.t_s;
    }
    if (s.t_s - last_horizontal_aiding_s > o.unaided_after_s &&
        s.t_s - last_unaided_s >= o.unaided_interval_s) {
      ins.fuse(ZeroHorizontalVelocity{}, Vec<2>::Zero(), R_unaided);
      last_unaided_s = s.t_s;
    }
    if (smoother) smoother->filtered(ins.belief(), s.t_s);
    const auto& x = ins.belief().mean;
    result.track.push_back({s.t_s, x.template get<kPos>(), x.template get<kVel>(), x.template get<kAtt>()});
    if (o.track_covariance) result.track_cov_pva.push_back(ins.belief().cov.template topLeftCorner<9, 9>());
    if constexpr (kMagWind) result.track_wind_ne.push_back(x.template get<kWind>());
  }
  if constexpr (kMagWind) result.earth_field_n = ins.belief().mean.template get<kEarthField>();
  if (smoother) {
    smoothed_track(*smoother, o.track_covariance, result);
    result.smoothing_segments = smoother->segments();
  }
  return result;
}

}  // namespace

InsReplayResult replay_ins(const FlightLog& log, const InsReplayOptions& o) {
  if (log.imu.empty()) throw std::invalid_argument("replay: the log has no IMU samples");
  return o.mag_wind_states ? replay_with<InsMagWindEkf>(log, o) : replay_with<InsEkf>(log, o);
}

}  // namespace uavkf::nav
