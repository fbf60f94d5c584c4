#pragma once
// The typed list of filters every property test runs over (STYLE.md 8): each case names a
// filter on the 2-D constant-velocity model with position measurements, in fixed and dynamic
// sizes, with the full or the square-root covariance. (Other sigma-point schemes are checked
// against the KF in test_filter_equivalence.cpp.)
#include <gtest/gtest.h>

#include "test_support.hpp"
#include "uavkf/core.hpp"

namespace uavkf::test {

// Belief construction and read-back for either representation.
template <class Belief>
Belief make_belief(const typename Belief::State& mean, const MatX& P) {
  using Cov = CovOf<typename Belief::State>;
  if constexpr (requires(Belief b) { b.sqrt_cov; }) {
    return Belief{mean, Cov(P.llt().matrixL())};
  } else {
    return Belief{mean, Cov(P)};
  }
}

inline Mat<4, 4> cv_transition(double dt) { return ConstantVelocity<2>{}.F(dt); }

// A dynamic-size constant-velocity model, for the Eigen::Dynamic code paths.
struct DynamicConstantVelocity {
  using State = VecX;
  ConstantVelocity<2> fixed{.q = 0.5};
  template <class T>
  VecT<T, Dynamic> operator()(const VecT<T, Dynamic>& x, double dt) const {
    return fixed(VecT<T, 4>(x), dt);
  }
  MatX F(double dt) const { return fixed.F(dt); }
  MatX Q(double dt) const { return fixed.Q(dt); }
};

struct DynamicPosition {
  static constexpr int kDim = Dynamic;
  int dim() const { return 2; }
  template <class T>
  VecT<T, Dynamic> operator()(const VecT<T, Dynamic>& x) const {
    return x.head(2);
  }
  MatX H() const { return PositionMeasurement<2>{}.H(); }
};

template <class F, class H>
struct Case {
  using Filter = F;
  using Belief = typename F::Belief;
  using State = typename F::State;
  using Measurement = H;
  static Filter make() {
    if constexpr (std::is_same_v<State, VecX>) {
      return Filter{DynamicConstantVelocity{}};
    } else {
      return Filter{ConstantVelocity<2>{.q = 0.5}};
    }
  }
  static State state(const Vec<4>& x) { return State(x); }
};

using CV = ConstantVelocity<2>;
using Pos = PositionMeasurement<2>;
using FilterCases = ::testing::Types<Case<Kf<CV>, Pos>, Case<Ekf<CV>, Pos>, Case<Ukf<CV>, Pos>,
                                     Case<SrUkf<CV>, Pos>, Case<Kf<DynamicConstantVelocity>, DynamicPosition>,
                                     Case<Ukf<DynamicConstantVelocity>, DynamicPosition>>;

// The fixture every typed suite starts from: a filter, a belief with a random SPD covariance,
// and a consistent 2-D position measurement with R = 0.25 I (m²).
template <class C>
class FilterTest : public ::testing::Test {
 protected:
  using Belief = typename C::Belief;
  using State = typename C::State;
  using Meas = typename C::Measurement;
  using Z = MeasVec<Meas, State>;
  using R = MeasCov<Meas, State>;

  typename C::Filter filter = C::make();
  Belief belief = make_belief<Belief>(C::state(Vec<4>(1.0, -2.0, 0.5, 0.3)), MatX(random_spd<4>(4, 2.0)));
  Meas h{};
  Z z = Z(Vec<2>(1.2, -1.8));
  R r = R(Mat<2, 2>(0.25 * Mat<2, 2>::Identity()));
};

// Names for the typed tests' output.
struct CaseNames {
  template <class T>
  static std::string GetName(int i) {
    static const char* names[] = {"Kf", "Ekf", "Ukf", "SrUkf", "KfDynamic", "UkfDynamic"};
    return names[i];
  }
};

}  // namespace uavkf::test
