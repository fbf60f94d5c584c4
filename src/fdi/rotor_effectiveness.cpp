#include "uavkf/fdi/rotor_effectiveness.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "uavkf/core/so3.hpp"

namespace uavkf::fdi {
namespace {

// ω + Δt J⁻¹(−ω × Jω) and its Jacobian I + Δt J⁻¹ ∂(−ω × Jω)/∂ω = I + Δt J⁻¹ ([Jω]× − [ω]× J).
Vec<3> rate_step(const Vec<3>& w, const Vec<3>& J, double dt, Mat<3, 3>* A) {
  const Vec<3> Jw = J.cwiseProduct(w);
  if (A) {
    Mat<3, 3> D = so3::hat(Jw) - so3::hat(w) * J.asDiagonal();
    *A = Mat<3, 3>::Identity() + dt * J.cwiseInverse().asDiagonal() * D;
  }
  return w - dt * J.cwiseInverse().cwiseProduct(w.cross(Jw));
}

}  // namespace

RotorAugmentedProcess::State RotorAugmentedProcess::operator()(const State& x, double dt,
                                                               Mat<7, 7>* J) const {
  State y = x;
  Mat<3, 3> A;
  const Vec<3> torque_rate =
      dt * inertia_kgm2.cwiseInverse().asDiagonal() * torque_per_effectiveness * x.tail<4>();
  y.head<3>() = rate_step(x.head<3>(), inertia_kgm2, dt, J ? &A : nullptr) + torque_rate;
  if (J) {
    J->setIdentity();
    J->topLeftCorner<3, 3>() = A;
    J->topRightCorner<3, 4>() = dt * inertia_kgm2.cwiseInverse().asDiagonal() * torque_per_effectiveness;
  }
  return y;
}

Mat<7, 7> RotorAugmentedProcess::Q(double dt) const {
  Mat<7, 7> Q = Mat<7, 7>::Zero();
  Q.diagonal() << Vec<3>::Constant(rate_q * dt), Vec<4>::Constant(effectiveness_q * dt);
  return Q;
}

Vec<4> RotorAugmentedMeasurement::operator()(const Vec<7>& x, Mat<4, 7>* J) const {
  if (J) {
    J->setZero();
    J->topLeftCorner<3, 3>().setIdentity();
    J->bottomRightCorner<1, 4>() = thrust_row.transpose();
  }
  Vec<4> z;
  z << x.head<3>(), thrust_row.dot(x.tail<4>());
  return z;
}

RotorEffectivenessEstimator::RotorEffectivenessEstimator(const RotorCraft& craft,
                                                         const RotorEffectivenessNoise& noise,
                                                         RotorEffectivenessMethod method)
    : craft_(craft),
      noise_(noise),
      method_(method),
      ekf_(RotorAugmentedProcess{}),
      fading_(noise.fading_forgetting, noise.fading_max) {
  if (!(craft.mass_kg > 0.0) || !(craft.thrust_coefficient > 0.0) ||
      !(craft.inertia_kgm2.array() > 0.0).all())
    throw std::invalid_argument("rotor effectiveness: mass, k_T and the inertia must be positive");
  if (!(noise.gyro_sigma_radps > 0.0) || !(noise.accel_sigma_mps2 > 0.0) || !(noise.initial_sigma > 0.0) ||
      !(noise.rate_process_sigma >= 0.0) || !(noise.effectiveness_walk >= 0.0) ||
      !std::isfinite(noise.rate_process_sigma) || !std::isfinite(noise.effectiveness_walk))
    throw std::invalid_argument(
        "rotor effectiveness: noise σ must be positive (process σ non-negative), finite");
  if (!(noise.fading_forgetting > 0.0 && noise.fading_forgetting < 1.0) || !(noise.fading_max >= 1.0) ||
      !std::isfinite(noise.fading_max))
    throw std::invalid_argument("rotor effectiveness: fading forgetting in (0, 1), its cap finite and >= 1");
  ekf_.model.inertia_kgm2 = craft.inertia_kgm2;
  ekf_.model.rate_q = noise.rate_process_sigma * noise.rate_process_sigma;
  ekf_.model.effectiveness_q = noise.effectiveness_walk * noise.effectiveness_walk;
  const double p0 = noise.initial_sigma * noise.initial_sigma;
  two_stage_.gamma.setOnes();
  two_stage_.P_gamma = p0 * Mat<4, 4>::Identity();
  augmented_.mean.setZero();
  augmented_.mean.tail<4>().setOnes();
  augmented_.cov.setZero();
  augmented_.cov.bottomRightCorner<4, 4>() = p0 * Mat<4, 4>::Identity();
}

Mat<3, 4> RotorEffectivenessEstimator::torque_matrix(const Vec<4>& speed) const {
  Mat<3, 4> M;
  for (int i = 0; i < 4; ++i) {
    const double w2 = speed(i) * speed(i);
    M.col(i) = craft_.rotor_b[i].cross(Vec<3>(0.0, 0.0, -craft_.thrust_coefficient * w2)) +
               Vec<3>(0.0, 0.0, craft_.spin[i] * craft_.torque_coefficient * w2);
  }
  return M;
}

Vec<4> RotorEffectivenessEstimator::thrust_row(const Vec<4>& speed) const {
  return -(craft_.thrust_coefficient / craft_.mass_kg) * speed.cwiseProduct(speed);
}

Status RotorEffectivenessEstimator::step(const ImuSample& imu, const Vec<4>& speed_at_start,
                                         const Vec<4>& speed_at_middle) {
  if (!std::isfinite(imu.dt_s) || !(imu.dt_s > 0.0) || !all_finite(imu.gyro_radps) ||
      !all_finite(imu.accel_mps2) || !all_finite(speed_at_start) || !all_finite(speed_at_middle))
    return Status::InvalidInput;
  const double gyro_var = noise_.gyro_sigma_radps * noise_.gyro_sigma_radps;
  const double dt = imu.dt_s;
  if (!started_) {  // the rates start at the first gyro sample, with its noise
    two_stage_.x_bar = imu.gyro_radps;
    two_stage_.P_bar = gyro_var * Mat<3, 3>::Identity();
    augmented_.mean.head<3>() = imu.gyro_radps;
    augmented_.cov.topLeftCorner<3, 3>() = gyro_var * Mat<3, 3>::Identity();
    started_ = true;
    return Status::Accepted;
  }
  Mat<4, 4> R = Mat<4, 4>::Zero();
  R.diagonal() << Vec<3>::Constant(gyro_var), noise_.accel_sigma_mps2 * noise_.accel_sigma_mps2;
  Vec<4> z;
  z << imu.gyro_radps, imu.accel_mps2.z();
  const Mat<3, 4> M = torque_matrix(speed_at_start);
  const Vec<4> c = thrust_row(speed_at_middle);
  if (method_ == RotorEffectivenessMethod::TwoStage) {
    TwoStageBelief<3, 4> b = two_stage_;
    Mat<3, 3> A;
    const Vec<3> w = b.x();
    // Linearised about the estimate: ω_k+1 ≈ f(ω̂) + A (ω − ω̂) + F γ, so u = f(ω̂) − A ω̂.
    const Vec<3> u = rate_step(w, craft_.inertia_kgm2, dt, &A) - A * w;
    const Mat<3, 4> F = dt * craft_.inertia_kgm2.cwiseInverse().asDiagonal() * M;
    const Mat<3, 3> Qx = ekf_.model.rate_q * dt * Mat<3, 3>::Identity();
    const Mat<4, 4> Qg = ekf_.model.effectiveness_q * dt * Mat<4, 4>::Identity();
    if (const Status s = TwoStageKf<3, 4>::predict(b, A, u, F, Qx, Qg); s != Status::Accepted) return s;
    Mat<4, 3> H = Mat<4, 3>::Zero();
    H.topRows<3>().setIdentity();
    Mat<4, 4> C = Mat<4, 4>::Zero();
    C.row(3) = c.transpose();
    const UpdateReport<4> r = TwoStageKf<3, 4>::update<4>(b, H, C, z, R);
    if (r.status != Status::Accepted) return r.status;
    two_stage_ = b;
    nis_ = r.nis;
    return Status::Accepted;
  }
  Gaussian<Vec<7>> b = augmented_;
  // Fading on γ's block: the congruence D P D with D = diag(1, 1, 1, √λ, ..), which keeps P
  // symmetric positive definite.
  const double root = std::sqrt(fading_.factor());
  b.cov.bottomRows<4>() *= root;
  b.cov.rightCols<4>() *= root;
  ekf_.model.torque_per_effectiveness = M;
  if (const Status s = ekf_.predict(b, dt); s != Status::Accepted) return s;
  const RotorAugmentedMeasurement h{c};
  const UpdateReport<4> r = ekf_.update(b, h, z, R, fading_);
  if (r.status != Status::Accepted) return r.status;
  augmented_ = b;
  nis_ = r.nis;
  return Status::Accepted;
}

Vec<4> RotorEffectivenessEstimator::effectiveness() const {
  return method_ == RotorEffectivenessMethod::TwoStage ? two_stage_.gamma : Vec<4>(augmented_.mean.tail<4>());
}

Mat<4, 4> RotorEffectivenessEstimator::covariance() const {
  return method_ == RotorEffectivenessMethod::TwoStage ? two_stage_.P_gamma
                                                       : Mat<4, 4>(augmented_.cov.bottomRightCorner<4, 4>());
}

double RotorEffectivenessEstimator::fading_factor() const {
  return method_ == RotorEffectivenessMethod::TwoStage ? 1.0 : fading_.factor();
}

Vec<4> RotorSpeedTrack::at(double t) {
  while (i_ + 1 < m_.size() && m_[i_ + 1].t_s <= t) ++i_;
  if (t <= m_[i_].t_s || i_ + 1 == m_.size()) return m_[i_].speed_radps;
  const MotorSample &a = m_[i_], &b = m_[i_ + 1];
  const double f = (t - a.t_s) / (b.t_s - a.t_s);
  return a.speed_radps + f * (b.speed_radps - a.speed_radps);
}

std::vector<RotorEffectivenessSample> estimate_rotor_effectiveness(
    const FlightLog& log, const RotorCraft& craft, const RotorEffectivenessNoise& noise,
    RotorEffectivenessMethod method, double history_period_s, std::size_t* skipped) {
  if (log.imu.empty() || log.motors.empty())
    throw std::invalid_argument("rotor effectiveness: the log needs IMU and motor (rotor speed) samples");
  RotorEffectivenessEstimator estimator(craft, noise, method);
  RotorSpeedTrack speeds(log.motors);
  std::vector<RotorEffectivenessSample> history;
  std::size_t refused = 0;
  double next_row = -std::numeric_limits<double>::infinity();
  for (const ImuSample& s : log.imu) {
    const Vec<4> start = speeds.at(s.t_s - s.dt_s);
    const Vec<4> middle = speeds.at(s.t_s - 0.5 * s.dt_s);
    if (estimator.step(s, start, middle) != Status::Accepted) {
      ++refused;
      continue;
    }
    if (s.t_s < next_row) continue;
    history.push_back({s.t_s, estimator.effectiveness(), estimator.covariance(), estimator.nis()});
    next_row = s.t_s + history_period_s;
  }
  if (skipped) *skipped = refused;
  return history;
}

void RotorFaultIsolator::step(const RotorEffectivenessSample& h) {
  const double sum = h.effectiveness.sum();
  for (int i = 0; i < 4; ++i) {
    const double others = (sum - h.effectiveness(i)) / 3.0;
    const double deficit = others - h.effectiveness(i);
    Vec<4> a = Vec<4>::Constant(1.0 / 3.0);  // deficit = aᵀ γ
    a(i) = -1.0;
    const double sigma = std::sqrt(a.dot(h.covariance * a));
    if (open_[i] >= 0) {
      if (deficit < 0.5 * options_.loss) {
        alarms_[open_[i]].end_s = h.t_s;
        open_[i] = -1;
        over_since_[i] = NAN;
      }
      continue;
    }
    if (deficit > options_.loss && deficit > options_.sigma_factor * sigma) {
      if (std::isnan(over_since_[i])) over_since_[i] = h.t_s;
      if (h.t_s - over_since_[i] >= options_.confirm_s) {
        open_[i] = static_cast<int>(alarms_.size());
        alarms_.push_back({h.t_s, std::numeric_limits<double>::infinity(), i, deficit});
      }
    } else {
      over_since_[i] = NAN;
    }
  }
}

std::vector<RotorFaultAlarm> isolate_rotor_faults(const std::vector<RotorEffectivenessSample>& history,
                                                  const RotorIsolationOptions& options) {
  RotorFaultIsolator isolator(options);
  for (const RotorEffectivenessSample& h : history) isolator.step(h);
  return isolator.alarms();
}

}  // namespace uavkf::fdi
