#pragma once
// Recursive least squares as the Kalman filter of a linear-in-parameters model (the survey's
// [13]): the parameters θ are the state, constant (Q = 0) or a random walk (Q per observation,
// which forgets old data as an exponential forgetting factor does), and each observation is
//   y = φᵀ θ + v,  v ~ N(0, σ²).
// It is Kf<LinearProcess> with the regressor row as H: the library's one correction kernel, so
// any correction policy applies (a χ² gate or Huber against outlying rows). With Q = 0 the
// estimate after n rows is the batch least-squares solution of those rows and the prior
// (Gauss–Markov; tests/sysid/test_recursive_least_squares.cpp checks it to 1e-9).
#include "uavkf/filters/kf.hpp"
#include "uavkf/models/linear.hpp"

namespace uavkf::sysid {

template <int P>
class RecursiveLeastSquares {
 public:
  using Belief = Gaussian<Vec<P>>;

  /// The prior on θ (a diffuse one for plain least squares) and the random walk per row.
  explicit RecursiveLeastSquares(const Belief& prior, const Mat<P, P>& random_walk = Mat<P, P>::Zero())
      : kf_(LinearProcess<P>{Mat<P, P>::Identity(), random_walk}), b_(prior) {}

  /// One row y = φᵀθ + v, σ_v = sigma, corrected through `policy`. Bad input (non-finite φ, y
  /// or σ, σ ≤ 0) is refused with Status::InvalidInput and leaves θ as it was. With a random
  /// walk, a row the policy rejects still advances it (P grows by Q: time passed, the row
  /// carried no information).
  template <class Policy = Standard>
  [[nodiscard]] UpdateReport<1> add(const Vec<P>& phi, double y, double sigma, Policy&& policy = {}) {
    UpdateReport<1> r;
    r.innovation.setZero();
    r.S.setZero();
    if (!phi.allFinite() || !std::isfinite(y) || !(sigma > 0.0) || !std::isfinite(sigma)) return r;
    if (!kf_.model.noise.isZero()) {
      const Status s = kf_.predict(b_, 1.0);  // one row's step of the random walk
      if (s != Status::Accepted) {
        r.status = s;
        return r;
      }
    }
    return kf_.update(b_, LinearObservation<1, P>{phi.transpose()}, Vec<1>(y), Mat<1, 1>(sigma * sigma),
                      std::forward<Policy>(policy));
  }

  const Belief& belief() const { return b_; }
  const Vec<P>& estimate() const { return b_.mean; }

 private:
  Kf<LinearProcess<P>> kf_;
  Belief b_;
};

}  // namespace uavkf::sysid
