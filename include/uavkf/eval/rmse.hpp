#pragma once
// The root mean square error of a run.
#include <cmath>
#include <cstddef>
#include <limits>

#include <Eigen/Core>

namespace uavkf::eval {

/// √(Σ ‖e_k‖² / n) over the errors added, a vector's Euclidean norm (the position error's
/// length, not per axis) or a scalar; NaN before the first.
class Rmse {
 public:
  template <class Derived>
  void add(const Eigen::MatrixBase<Derived>& e) {
    add_squared(e.squaredNorm());
  }
  void add(double e) { add_squared(e * e); }
  void add_squared(double e_sq) {
    sum_sq_ += e_sq;
    ++n_;
  }
  [[nodiscard]] double value() const {
    return n_ > 0 ? std::sqrt(sum_sq_ / static_cast<double>(n_)) : std::numeric_limits<double>::quiet_NaN();
  }
  [[nodiscard]] std::size_t count() const { return n_; }

 private:
  double sum_sq_ = 0.0;
  std::size_t n_ = 0;
};

}  // namespace uavkf::eval
