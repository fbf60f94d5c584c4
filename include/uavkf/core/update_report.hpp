#pragma once
// Every measurement update leaves a record (STYLE.md 6): what was decided and the numbers
// behind it, so gating, tuning and fault detection read data rather than logs.
#include <array>
#include <limits>
#include <type_traits>
#include <vector>

#include "uavkf/core/status.hpp"
#include "uavkf/core/types.hpp"

namespace uavkf {

template <int M>
struct UpdateReport {
  Status status = Status::InvalidInput;
  Vec<M> innovation;    ///< ν = z ⊟ ẑ at the (last) linearisation point
  Mat<M, M> S;          ///< innovation covariance Pzz + R (R: nominal or the policy's estimate;
                        ///< before any re-weighting)
  double nis = 0.0;     ///< normalised innovation squared νᵀ S⁻¹ ν
  double weight = 0.0;  ///< weight the policy gave the measurement (1 = nominal, 0 = rejected)
  /// NIS over the policy's gate threshold (> 1 fails the gate); NaN when it has no gate.
  double test_ratio = std::numeric_limits<double>::quiet_NaN();
  int iterations = 0;  ///< linearisations evaluated (iterated EKF, iterative policies)
};

// Per-row storage for sequential updates: a std::array for a fixed size, a vector otherwise.
template <class T, int M>
using PerRow = std::conditional_t<M == Dynamic, std::vector<T>, std::array<T, (M > 0 ? M : 1)>>;

template <int M>
struct SequentialReport {
  /// Accepted when at least one row was fused, GatedOut when every row was rejected,
  /// InvalidInput / NumericalFailure when the update as a whole was refused.
  Status status = Status::InvalidInput;
  PerRow<Status, M> row_status{};
  Vec<M> innovation;           ///< whitened innovation of each row at the moment it was processed
  Vec<M> innovation_variance;  ///< its whitened variance then, P̃zz + 1 (diagonal R: S / σ²)
  Vec<M> nis;                  ///< per-row normalised innovation squared
  Vec<M> weight;               ///< per-row policy weight
  Vec<M> test_ratio;           ///< per-row test ratio (NaN when the policy has no gate)
  int fused = 0;               ///< rows fused
};

}  // namespace uavkf
