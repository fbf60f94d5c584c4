#pragma once
// Fixed-interval Rauch–Tung–Striebel smoothing of the error-state INS (nav/ins/ins_filter.hpp with
// the EKF) with one stored epoch per aiding update instead of one per IMU sample.
//
// An epoch is an IMU step whose updates changed the belief. Between two epochs k and k+1 the
// filter only predicts, over the IMU steps i = 1..m with Jacobians F_i (the mechanisation's,
// nav/ins/mechanisation.hpp, at the mean the EKF linearised at), so
//   cov(x_k, x_k+1) = P_k Φᵀ,   Φ = F_m ⋯ F_2 F_1
// exactly for the EKF (each step's C_i,i+1 = P_i F_iᵀ, the process noise independent of
// x_k), and the RTS gain over the interval is the product of the per-step gains:
//   G_k = P_k Φᵀ (P⁻_k+1)⁻¹ = G_k,1 G_k,2 ⋯ G_k,m   (G_k,i = P_i F_iᵀ (P⁻_i+1)⁻¹, P⁻_i+1 = P_i+1).
// Φ is accumulated in N² per step from F's 9 dynamic rows, the gain formed once per epoch
// (Rauch, Tung & Striebel 1965; on the manifold as filters/rts_smoother.hpp):
//   x^s_k = x_k ⊞ G_k (x^s_k+1 ⊟ x⁻_k+1),   P^s_k = P_k + G_k (P^s_k+1 − P⁻_k+1) G_kᵀ.
// An epoch holds its filtered mean, the prediction that reached it and its gain to the next
// (N² + 2 means: 2.3 kB for the 16-state INS); the covariances, N² each more, only when
// asked for. For the UKF the chained Φ is the linearisation the EKF would use, not the
// sigma-point cross-covariance: smooth the EKF.
//
// Use, with the INS's public API only: start() after initialise(); at each IMU sample
// predicted() after predict() and filtered() after that sample's updates. A belief set by
// other means than prediction and update (reset_position) starts a new segment (restart()):
// the epochs before it are smoothed apart from those after.
#include <vector>

#include "uavkf/core/gaussian.hpp"
#include "uavkf/core/numerics.hpp"
#include "uavkf/core/status.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/mechanisation.hpp"

namespace uavkf::nav {

template <InsStateLayout S>
struct SmoothedEpoch {
  double t_s;
  Gaussian<S> belief;  ///< covariance NaN unless the smoother keeps covariances
};

template <InsStateLayout S>
class InsRtsSmoother {
 public:
  static constexpr int N = kDof<S>;
  using Belief = Gaussian<S>;
  using Cov = CovOf<S>;

  /// gravity_mps2: the INS's (InsParams); keep_covariance: smooth the covariance too.
  explicit InsRtsSmoother(double gravity_mps2, bool keep_covariance = false);

  /// The first filtered belief, at t_s.
  void start(const Belief& filtered, double t_s);
  /// A belief set outside prediction and update (a reset): a new segment from it.
  void restart(const Belief& reset, double t_s) { start_segment(reset, t_s); }
  /// After the INS's predict(imu): its predicted belief.
  void predicted(const ImuSample& imu, const Belief& predicted);
  /// After the sample's updates: an epoch when they changed the covariance.
  void filtered(const Belief& filtered, double t_s);

  std::size_t epochs() const { return epochs_.size(); }
  int segments() const { return segments_; }

  /// The backward pass: one smoothed belief per epoch, oldest first. NumericalFailure when
  /// a predicted covariance was not positive definite.
  [[nodiscard]] Status smooth(std::vector<SmoothedEpoch<S>>& out) const;

 private:
  struct Epoch {
    double t_s;
    S filtered_mean;
    S predicted_mean;  ///< x⁻ from the epoch before (not used for a segment's first)
    Cov gain;          ///< G to the next epoch (zero for a segment's last)
    bool linked;       ///< reached from the epoch before by prediction
  };

  void start_segment(const Belief& b, double t_s);

  BasicInsMechanisation<S> mechanisation_;
  bool keep_covariance_;
  std::vector<Epoch> epochs_;
  std::vector<Cov> filtered_cov_, predicted_cov_;  ///< with keep_covariance_
  S last_mean_;                                    ///< where the next predict linearises
  Cov last_epoch_cov_;                             ///< P_k
  Cov phi_;                                        ///< Φ since the last epoch
  Belief pending_;                                 ///< the belief after the last predict
  int segments_ = 0;
  Status status_ = Status::InvalidInput;  ///< until start()
};

extern template class InsRtsSmoother<InsState>;
extern template class InsRtsSmoother<InsMagWindState>;

}  // namespace uavkf::nav
