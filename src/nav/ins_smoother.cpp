#include "uavkf/nav/ins_smoother.hpp"

#include <limits>

namespace uavkf::nav {

template <InsStateLayout S>
InsRtsSmoother<S>::InsRtsSmoother(double gravity_mps2, bool keep_covariance)
    : keep_covariance_(keep_covariance) {
  mechanisation_.gravity_mps2 = gravity_mps2;
}

template <InsStateLayout S>
void InsRtsSmoother<S>::start(const Belief& filtered, double t_s) {
  epochs_.clear();
  filtered_cov_.clear();
  predicted_cov_.clear();
  segments_ = 0;
  status_ = Status::Accepted;
  start_segment(filtered, t_s);
}

template <InsStateLayout S>
void InsRtsSmoother<S>::start_segment(const Belief& b, double t_s) {
  epochs_.push_back({t_s, b.mean, b.mean, Cov::Zero(), false});
  if (keep_covariance_) {
    filtered_cov_.push_back(b.cov);
    predicted_cov_.push_back(b.cov);
  }
  last_mean_ = b.mean;
  last_epoch_cov_ = b.cov;
  phi_.setIdentity();
  pending_ = b;
  ++segments_;
}

template <InsStateLayout S>
void InsRtsSmoother<S>::predicted(const ImuSample& imu, const Belief& predicted) {
  if (epochs_.empty()) return;  // before start(): nothing to chain onto
  mechanisation_.delta_angle = imu.delta_angle_rad;
  mechanisation_.delta_velocity = imu.delta_velocity_mps;
  Cov F;
  mechanisation_(last_mean_, imu.dt_s, &F);
  // Φ ← F Φ: F's rows from kDynamicDof on are the identity's, so are Φ's.
  constexpr int D = BasicInsMechanisation<S>::kDynamicDof;
  const Mat<D, N> top = F.template topRows<D>() * phi_;
  phi_.template topRows<D>() = top;
  pending_ = predicted;
  last_mean_ = predicted.mean;
}

template <InsStateLayout S>
void InsRtsSmoother<S>::filtered(const Belief& filtered, double t_s) {
  if (epochs_.empty()) return;  // before start()
  last_mean_ = filtered.mean;
  if (filtered.cov == pending_.cov) return;  // nothing fused: the interval goes on
  // G_k = P_k Φᵀ (P⁻)⁻¹, i.e. Gᵀ = (P⁻)⁻¹ Φ P_k (P⁻ and P_k symmetric).
  Eigen::LLT<Cov> llt;
  if (factor_llt(pending_.cov, llt))
    epochs_.back().gain = llt.solve(phi_ * last_epoch_cov_).transpose();
  else
    status_ = Status::NumericalFailure;
  epochs_.push_back({t_s, filtered.mean, pending_.mean, Cov::Zero(), true});
  if (keep_covariance_) {
    filtered_cov_.push_back(filtered.cov);
    predicted_cov_.push_back(pending_.cov);
  }
  last_epoch_cov_ = filtered.cov;
  phi_.setIdentity();
}

template <InsStateLayout S>
Status InsRtsSmoother<S>::smooth(std::vector<SmoothedEpoch<S>>& out) const {
  if (epochs_.empty()) return Status::InvalidInput;
  if (status_ != Status::Accepted) return status_;
  const std::size_t n = epochs_.size();
  const Cov unknown = Cov::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<SmoothedEpoch<S>> s(n);
  s.back() = {epochs_.back().t_s,
              {epochs_.back().filtered_mean, keep_covariance_ ? filtered_cov_.back() : unknown}};
  for (std::size_t k = n - 1; k-- > 0;) {
    const Epoch& e = epochs_[k];
    const Epoch& next = epochs_[k + 1];
    s[k].t_s = e.t_s;
    if (!next.linked) {  // a segment's last epoch: its filtered belief
      s[k].belief = {e.filtered_mean, keep_covariance_ ? filtered_cov_[k] : unknown};
      continue;
    }
    s[k].belief.mean =
        boxplus(e.filtered_mean, TangentOf<S>(e.gain * boxminus(s[k + 1].belief.mean, next.predicted_mean)));
    if (keep_covariance_) {
      s[k].belief.cov =
          filtered_cov_[k] + e.gain * (s[k + 1].belief.cov - predicted_cov_[k + 1]) * e.gain.transpose();
      symmetrize(s[k].belief.cov);
      if (!all_finite(s[k].belief.cov)) return Status::NumericalFailure;
    } else {
      s[k].belief.cov = unknown;
    }
  }
  out = std::move(s);
  return Status::Accepted;
}

template class InsRtsSmoother<InsState>;
template class InsRtsSmoother<InsMagWindState>;

}  // namespace uavkf::nav
