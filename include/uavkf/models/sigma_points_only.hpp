#pragma once
// A model with its matrices hidden: the same f or h and Q, but no F(dt) or H(), so that the UKF
// propagates sigma points through it instead of taking a declared-linear model's exact moments
// (filters/ukf.hpp). For comparing the unscented transform with the KF on the same linear
// model (test_filter_equivalence.cpp, the UKF/sigma_points benchmarks).
#include "uavkf/core/model.hpp"

namespace uavkf {

template <ProcessModel Fm>
struct SigmaPointsOnlyProcess {
  using State = typename Fm::State;
  Fm model;
  State operator()(const State& x, double dt) const { return model(x, dt); }
  decltype(auto) Q(double dt) const { return model.Q(dt); }
};

template <class Hm>
struct SigmaPointsOnlyMeasurement {
  static constexpr int kDim = Hm::kDim;
  Hm model;
  int dim() const { return model.dim(); }
  template <class X>
  MeasVec<Hm, X> operator()(const X& x) const {
    return model(x);
  }
  static Vec<kDim> residual(const Vec<kDim>& a, const Vec<kDim>& b) {
    return measurement_residual<Hm, kDim>(a, b);
  }
};

}  // namespace uavkf
