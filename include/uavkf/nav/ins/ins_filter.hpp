#pragma once
// The error-state INS as a core (nav/ins/filter_core.hpp: belief, initialisation, strapdown
// prediction, resets, sequential row fusion) and a set of aiding sources (nav/ins/aid/, one
// file per source with its parameters, model, validity, control logic and report, as PX4
// EKF2's aid_sources/). `ins.fuse(sample)` goes to the one source that takes the sample's type;
// `ins.source<GnssAid>()` is that source: its params, its rows' policies, its control state.
//
//   InsEkf / InsUkf              GNSS, baro, magnetometer heading, range, flow, UWB, ZUPT
//   InsMagWindEkf / InsMagWindUkf  PX4 EKF2's 24 states (Earth and body magnetic field, wind):
//                                the three-axis magnetometer instead of the heading, and drag
//
// Samples are fused in the order they are given, at the current state: offline by validity
// time, or at the delayed horizon of nav/fusion_horizon.hpp in real time.
#include <cstddef>
#include <type_traits>
#include <utility>

#include "uavkf/nav/ins/aids.hpp"
#include "uavkf/nav/ins/filter_core.hpp"

namespace uavkf::nav {

/// The whole estimator state, to read and set at once (checkpoints, resets, tests): the core's
/// (belief, body rate, ground plane) and every source whole (its params, its policies' state —
/// the gates' lock-out counters —, its control state: the Earth field placed, the accuracy scales).
template <class Core, class... Sources>
struct InsFilterState {
  typename Core::CoreState core;
  AidSet<Sources...> sources;
};

/// Whether exactly one of the sources fuses samples of type S into the core (at namespace
/// scope, so that the out-of-class definitions below can name it: clang 14 does not look a
/// trailing requires-clause up in the class).
template <class A, class Core, class S>
concept FusesInto = requires(A& a, Core& c, const S& s) {
  a.fuse(c, s);
};
template <class Core, class S, class... Sources>
inline constexpr bool kOneSourceTakes = (std::size_t{FusesInto<Sources, Core, S>} + ... + 0) == 1;

template <class Filter, class... Sources>
class InsFilter : public InsCore<Filter> {
 public:
  using Core = InsCore<Filter>;

 private:
  template <class A, class S>
  static constexpr bool takes() {
    return FusesInto<A, Core, S>;
  }
  template <class S>
  static constexpr bool takes_one() {
    return kOneSourceTakes<Core, S, Sources...>;
  }
  template <class S>
  static constexpr std::size_t source_index() {
    constexpr bool match[] = {takes<Sources, S>()...};
    for (std::size_t i = 0; i < sizeof...(Sources); ++i)
      if (match[i]) return i;
    return sizeof...(Sources);
  }
  template <class T>
  struct Type {
    using type = T;
  };
  template <class S>
  static constexpr auto report_type() {
    if constexpr (takes_one<S>())
      return Type<typename std::tuple_element_t<source_index<S>(), std::tuple<Sources...>>::Report>{};
    else
      return Type<void>{};
  }

 public:
  using typename Core::Belief;
  using typename Core::State;
  using EstimatorState = InsFilterState<Core, Sources...>;

  /// The core's parameters, and the sources configured as in `aids` (those not in it: defaults).
  explicit InsFilter(InsParams p = {}, const InsAids& aids = {})
      : Core(p), sources_{{pick<Sources>(aids)...}} {}

  /// Levelling and TRIAD heading (InsCore::initialise); the sources start again (the range
  /// finder places the ground on its next reading, the reading places the Earth field).
  Status initialise(const ImuSample& imu, const Vec<3>* mag_b, const Vec<3>& p_n, double position_sigma_m,
                    double baro_bias_m = 0.0);
  Status initialise(const Eigen::Quaterniond& q_nb, double heading_sigma_rad, const Vec<3>& p_n,
                    double position_sigma_m, double baro_bias_m = 0.0,
                    const Vec<3>& omega_b = Vec<3>::Zero());

  /// Whether exactly one source takes samples of type S, and its report type (void if none).
  template <class S>
  static constexpr bool kTakes = takes_one<S>();
  template <class S>
  using ReportFor = typename decltype(report_type<S>())::type;

  // The library's sample types as member functions defined out of the class (not inline),
  // so the explicit instantiations (src/nav/ins_filter_*.cpp) compile them once and every
  // other program links them, at any optimisation level; any other type a source takes goes
  // through the template below.
  ReportFor<GnssSample> fuse(const GnssSample& s) requires
      kOneSourceTakes<InsCore<Filter>, GnssSample, Sources...>;
  ReportFor<BaroSample> fuse(const BaroSample& s) requires
      kOneSourceTakes<InsCore<Filter>, BaroSample, Sources...>;
  ReportFor<MagSample> fuse(const MagSample& s) requires
      kOneSourceTakes<InsCore<Filter>, MagSample, Sources...>;
  ReportFor<RangeSample> fuse(const RangeSample& s) requires
      kOneSourceTakes<InsCore<Filter>, RangeSample, Sources...>;
  ReportFor<FlowSample> fuse(const FlowSample& s) requires
      kOneSourceTakes<InsCore<Filter>, FlowSample, Sources...>;
  ReportFor<UwbAnchoredRange> fuse(const UwbAnchoredRange& s) requires
      kOneSourceTakes<InsCore<Filter>, UwbAnchoredRange, Sources...>;
  ReportFor<ZeroVelocityTag> fuse(const ZeroVelocityTag& s) requires
      kOneSourceTakes<InsCore<Filter>, ZeroVelocityTag, Sources...>;
  ReportFor<DragSample> fuse(const DragSample& s) requires
      kOneSourceTakes<InsCore<Filter>, DragSample, Sources...>;
  template <class S>
  requires kTakes<S> ReportFor<S> fuse(const S& s) { return dispatch(s); }
  using Core::fuse;  // any other measurement model, ungated

  template <class A>
  static constexpr bool kHas = AidSet<Sources...>::template kHas<A>;
  template <class A>
  A& source() {
    return sources_.template get<A>();
  }
  template <class A>
  const A& source() const {
    return sources_.template get<A>();
  }
  AidSet<Sources...>& sources() { return sources_; }
  const AidSet<Sources...>& sources() const { return sources_; }

  EstimatorState state() const { return {Core::core_state(), sources_}; }
  void set_state(const EstimatorState& s) {
    Core::set_core_state(s.core);
    sources_ = s.sources;
  }

 private:
  // The `if constexpr`: clang 14 instantiates a constrained member in an explicit
  // instantiation even when its constraint fails (C++20 [temp.explicit]/10 says it must not);
  // such a member's ReportFor is void and its body empty.
  template <class S>
  ReportFor<S> dispatch(const S& s) {
    if constexpr (kTakes<S>)
      return std::get<source_index<S>()>(sources_.sources).fuse(static_cast<Core&>(*this), s);
  }

  void started(const Vec<3>* mag_b) {
    sources_.for_each([&](auto& a) {
      if constexpr (requires { a.on_initialise(static_cast<Core&>(*this), mag_b); })
        a.on_initialise(static_cast<Core&>(*this), mag_b);
    });
  }

  template <class A>
  static A pick(const InsAids& aids) {
    if constexpr (InsAids::kHas<A>)
      return aids.get<A>();
    else
      return A{};
  }

  AidSet<Sources...> sources_;
};

template <class Filter, class... Sources>
Status InsFilter<Filter, Sources...>::initialise(const ImuSample& imu, const Vec<3>* mag_b, const Vec<3>& p_n,
                                                 double position_sigma_m, double baro_bias_m) {
  const Status s = Core::initialise(imu, mag_b, p_n, position_sigma_m, baro_bias_m);
  if (s == Status::Accepted) started(mag_b);
  return s;
}
template <class Filter, class... Sources>
Status InsFilter<Filter, Sources...>::initialise(const Eigen::Quaterniond& q_nb, double heading_sigma_rad,
                                                 const Vec<3>& p_n, double position_sigma_m,
                                                 double baro_bias_m, const Vec<3>& omega_b) {
  const Status s = Core::initialise(q_nb, heading_sigma_rad, p_n, position_sigma_m, baro_bias_m, omega_b);
  if (s == Status::Accepted) started(nullptr);
  return s;
}
template <class Filter, class... Sources>
auto InsFilter<Filter, Sources...>::fuse(const GnssSample& s) -> ReportFor<GnssSample>
requires kOneSourceTakes<InsCore<Filter>, GnssSample, Sources...> { return dispatch(s); }
template <class Filter, class... Sources>
auto InsFilter<Filter, Sources...>::fuse(const BaroSample& s) -> ReportFor<BaroSample>
requires kOneSourceTakes<InsCore<Filter>, BaroSample, Sources...> { return dispatch(s); }
template <class Filter, class... Sources>
auto InsFilter<Filter, Sources...>::fuse(const MagSample& s) -> ReportFor<MagSample>
requires kOneSourceTakes<InsCore<Filter>, MagSample, Sources...> { return dispatch(s); }
template <class Filter, class... Sources>
auto InsFilter<Filter, Sources...>::fuse(const RangeSample& s) -> ReportFor<RangeSample>
requires kOneSourceTakes<InsCore<Filter>, RangeSample, Sources...> { return dispatch(s); }
template <class Filter, class... Sources>
auto InsFilter<Filter, Sources...>::fuse(const FlowSample& s) -> ReportFor<FlowSample>
requires kOneSourceTakes<InsCore<Filter>, FlowSample, Sources...> { return dispatch(s); }
template <class Filter, class... Sources>
auto InsFilter<Filter, Sources...>::fuse(const UwbAnchoredRange& s) -> ReportFor<UwbAnchoredRange>
requires kOneSourceTakes<InsCore<Filter>, UwbAnchoredRange, Sources...> { return dispatch(s); }
template <class Filter, class... Sources>
auto InsFilter<Filter, Sources...>::fuse(const ZeroVelocityTag& s) -> ReportFor<ZeroVelocityTag>
requires kOneSourceTakes<InsCore<Filter>, ZeroVelocityTag, Sources...> { return dispatch(s); }
template <class Filter, class... Sources>
auto InsFilter<Filter, Sources...>::fuse(const DragSample& s) -> ReportFor<DragSample>
requires kOneSourceTakes<InsCore<Filter>, DragSample, Sources...> { return dispatch(s); }

using InsEkf = InsFilter<Ekf<InsMechanisation>, GnssAid, BaroAid, MagHeadingAid, RangeAid, FlowAid, UwbAid,
                         ZeroVelocityAid>;
using InsUkf = InsFilter<Ukf<InsMechanisation>, GnssAid, BaroAid, MagHeadingAid, RangeAid, FlowAid, UwbAid,
                         ZeroVelocityAid>;
using InsMagWindEkf = InsFilter<Ekf<InsMagWindMechanisation>, GnssAid, BaroAid, MagFieldAid, RangeAid,
                                FlowAid, UwbAid, ZeroVelocityAid, DragAid>;
using InsMagWindUkf = InsFilter<Ukf<InsMagWindMechanisation>, GnssAid, BaroAid, MagFieldAid, RangeAid,
                                FlowAid, UwbAid, ZeroVelocityAid, DragAid>;

// The four are compiled in the library (src/nav/ins_filter_*.cpp): a program links their
// out-of-class members (initialisation, prediction, the fusion of each sample type: the
// heaviest code of the library to compile) instead of instantiating them again; the inline
// ones it still instantiates. Build against the library with the Eigen settings and
// instruction set it was built with (as for any compiled Eigen code).
extern template class InsCore<Ekf<InsMechanisation>>;
extern template class InsCore<Ukf<InsMechanisation>>;
extern template class InsCore<Ekf<InsMagWindMechanisation>>;
extern template class InsCore<Ukf<InsMagWindMechanisation>>;
extern template class InsFilter<Ekf<InsMechanisation>, GnssAid, BaroAid, MagHeadingAid, RangeAid, FlowAid,
                                UwbAid, ZeroVelocityAid>;
extern template class InsFilter<Ukf<InsMechanisation>, GnssAid, BaroAid, MagHeadingAid, RangeAid, FlowAid,
                                UwbAid, ZeroVelocityAid>;
extern template class InsFilter<Ekf<InsMagWindMechanisation>, GnssAid, BaroAid, MagFieldAid, RangeAid,
                                FlowAid, UwbAid, ZeroVelocityAid, DragAid>;
extern template class InsFilter<Ukf<InsMagWindMechanisation>, GnssAid, BaroAid, MagFieldAid, RangeAid,
                                FlowAid, UwbAid, ZeroVelocityAid, DragAid>;

}  // namespace uavkf::nav
