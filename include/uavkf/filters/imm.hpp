#pragma once
// Interacting multiple model estimator (Blom & Bar-Shalom, IEEE TAC 33(8), 1988; Bar-Shalom,
// Li & Kirubarajan, "Estimation with Applications to Tracking and Navigation", 2001,
// sec. 11.6.6) over K mode filters of one type (Kf, Ekf, Ukf), which differ by parameters
// (process noise, and per update the measurement noise). With Π_ij = P(mode j now | mode i
// before), rows summing to 1, and μ_i the mode probabilities, one cycle is:
//
//   predict:  c̄_j = Σ_i Π_ij μ_i,   μ_i|j = Π_ij μ_i / c̄_j                 (mixing probabilities)
//             x0_j, P0_j = moment match of Σ_i μ_i|j N(x_i, P_i)          (mixing)
//             each mode filter j predicts (x0_j, P0_j);  μ_j ← c̄_j
//   update:   each mode filter j updates with z;  Λ_j = N(ν_j; 0, S_j)     (mode-matched filtering)
//             μ_j ← Λ_j μ_j / Σ_i Λ_i μ_i                                  (mode probabilities)
//   output:   moment match of Σ_j μ_j N(x_j, P_j)                          (combination)
//
// Π applies once per predict() call, so it is a per-step matrix for the step in use.
// Several updates between predictions multiply their likelihoods, as Bayes' rule does.
// On a manifold the matched mean is the fixed point x̄ ← x̄ ⊞ Σ_i w_i (x_i ⊟ x̄) (Hertzberg et
// al. 2013, eq. 21) and P = Σ_i w_i (P_i + d_i d_iᵀ), d_i = x_i ⊟ x̄; using P_i, which lives in
// x_i's tangent, in x̄'s neglects the tangent transport: first order, exact for vector states.
#include <array>
#include <cmath>
#include <concepts>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include <Eigen/Cholesky>

#include "uavkf/filters/measurement_update.hpp"

namespace uavkf {

/// A filter usable as an IMM mode: full-covariance Gaussian belief and the shared interface.
template <class F>
concept ImmModeFilter = std::same_as<typename F::Belief, Gaussian<typename F::State>> &&
    requires(const F& f, typename F::Belief& b, double dt) {
  { f.predict(b, dt) } -> std::same_as<Status>;
};

// Moment-matched Gaussian of the mixture Σ_i w_i N(x_i, P_i) (Σ w_i = 1), the mean found by
// the fixed point started at `start`: one step is exact for vector states.
template <ManifoldState X, std::size_t K>
Gaussian<X> moment_match(const std::array<Gaussian<X>, K>& parts, const Vec<static_cast<int>(K)>& w,
                         const X& start) {
  constexpr int kMaxIterations = 20;
  X mean = start;
  const int n = dof(mean);
  for (int it = 0; it < kMaxIterations; ++it) {
    TangentOf<X> step = TangentOf<X>::Zero(n);
    for (std::size_t i = 0; i < K; ++i) step += w(i) * boxminus(parts[i].mean, mean);
    mean = boxplus(mean, step);
    if (EuclideanState<X> || step.norm() < 1e-12) break;
  }
  CovOf<X> P = CovOf<X>::Zero(n, n);
  for (std::size_t i = 0; i < K; ++i) {
    const TangentOf<X> d = boxminus(parts[i].mean, mean);
    P += w(i) * (parts[i].cov + d * d.transpose());
  }
  symmetrize(P);
  return {mean, P};
}

/// One correction policy per mode, for policies with state (see Imm::update).
template <class P, int K>
concept PerModePolicies = std::same_as<P, std::array<typename P::value_type, K>>;

/// The estimator's whole state, a plain value: the mode-conditioned beliefs and μ.
template <ManifoldState X, int K>
struct ImmBelief {
  std::array<Gaussian<X>, K> modes;  ///< belief conditioned on each mode
  Vec<K> probabilities;              ///< μ_j = P(mode j | measurements so far)

  /// The combined estimate: the moment-matched Gaussian of the mixture, its mean sought from
  /// the most probable mode's (the chart where the mixture mass is).
  Gaussian<X> combined() const {
    Eigen::Index best = 0;
    probabilities.maxCoeff(&best);
    return moment_match(modes, probabilities, modes[best].mean);
  }
};

struct ImmOptions {
  /// Lower bound on every mode probability (dimensionless, default 1e-9), so a mode whose
  /// probability has collapsed can still come back when its model fits again.
  double probability_floor = 1e-9;
};

template <int M, int K>
struct ImmUpdateReport {
  /// Accepted when at least one mode fused z. Otherwise GatedOut (every mode gated z),
  /// InvalidInput or NumericalFailure, and the whole IMM belief is unchanged.
  Status status = Status::InvalidInput;
  std::array<UpdateReport<M>, K> modes;    ///< each mode filter's own record
  Vec<K> log_likelihood = Vec<K>::Zero();  ///< log Λ_j that updated μ_j (neutral if failed)
};

template <ImmModeFilter Filter, int K>
class Imm {
  static_assert(K >= 1, "an IMM needs at least one mode");

 public:
  using State = typename Filter::State;
  using Belief = ImmBelief<State, K>;
  using Probabilities = Vec<K>;
  using Transition = Mat<K, K>;

  /// `transition(i, j)` = P(mode j at step k+1 | mode i at step k). Throws
  /// std::invalid_argument unless every entry is finite and in [0, 1], every row sums to 1,
  /// every mode can be entered (a positive entry in its column) and 0 < K·floor < 1.
  Imm(std::array<Filter, K> mode_filters, const Transition& transition, ImmOptions opts = {})
      : filters_(std::move(mode_filters)), transition_(transition), options_(opts) {
    if (!all_finite(transition_) || (transition_.array() < 0.0).any() || (transition_.array() > 1.0).any())
      throw std::invalid_argument("Imm: transition matrix entries must be finite, in [0, 1]");
    if (((transition_.rowwise().sum().array() - 1.0).abs() > kSumTolerance).any())
      throw std::invalid_argument("Imm: every transition matrix row must sum to 1");
    if ((transition_.colwise().maxCoeff().array() <= 0.0).any())
      throw std::invalid_argument("Imm: a transition matrix column is zero (mode unreachable)");
    if (!(options_.probability_floor > 0.0) || !(K * options_.probability_floor < 1.0))
      throw std::invalid_argument("Imm: probability_floor must satisfy 0 < K * floor < 1");
  }

  const std::array<Filter, K>& mode_filters() const { return filters_; }
  const Transition& transition() const { return transition_; }
  const ImmOptions& options() const { return options_; }

  /// Every mode starts from `prior`; throws std::invalid_argument unless `probabilities` are
  /// finite, non-negative and sum to 1. The floor is applied.
  Belief initial_belief(const Gaussian<State>& prior, const Probabilities& probabilities) const {
    if (!all_finite(probabilities) || (probabilities.array() < 0.0).any() ||
        std::abs(probabilities.sum() - 1.0) > kSumTolerance)
      throw std::invalid_argument("Imm: initial probabilities must be >= 0 and sum to 1");
    Belief b;
    b.modes.fill(prior);
    b.probabilities = floored(probabilities);
    return b;
  }

  /// Mixing, then each mode filter's prediction by dt. Any failure (invalid input, or a mode
  /// filter's status) is returned with the belief unchanged: the modes stay in step in time.
  [[nodiscard]] Status predict(Belief& b, double dt) const {
    if (!std::isfinite(dt) || dt < 0.0 || !is_valid(b)) return Status::InvalidInput;
    const Probabilities predicted = transition_.transpose() * b.probabilities;  // c̄_j > 0
    std::array<Gaussian<State>, K> mixed = b.modes;
    for (int j = 0; j < K; ++j) {
      const Probabilities mixing = transition_.col(j).cwiseProduct(b.probabilities) / predicted(j);
      mixed[j] = moment_match(b.modes, mixing, b.modes[j].mean);
      if (const Status s = filters_[j].predict(mixed[j], dt); s != Status::Accepted) return s;
    }
    b.modes = mixed;
    b.probabilities = floored(predicted / predicted.sum());  // the sum drifts by Π's rounding
    return Status::Accepted;
  }

  /// Mode-matched update with the same R in every mode.
  template <class Hm, class Policy = Standard>
  requires MeasurementModel<Hm, State>
  [[nodiscard]] ImmUpdateReport<Hm::kDim, K> update(Belief& b, const Hm& h, const MeasVec<Hm, State>& z,
                                                    const MeasCov<Hm, State>& R, Policy&& policy = {}) const {
    std::array<MeasCov<Hm, State>, K> R_per_mode;
    R_per_mode.fill(R);
    return update(b, h, z, R_per_mode, policy);
  }

  /// Mode-matched update with R_per_mode[j] in mode j (e.g. nominal vs degraded sensor).
  /// `policy` is either one policy shared by the modes (stateless ones: Standard) or a
  /// std::array of K, one per mode, for policies with state (a gate's lock-out counter, an
  /// adaptive noise estimate), which must follow a single mode's innovations.
  /// A mode that gates z keeps its prior but is still weighed by its N(ν; 0, S): the gate
  /// decides whether to correct the state, not how likely z is under the mode, and that z is
  /// an outlier for the mode is evidence against it. A mode whose update fails numerically
  /// has no likelihood; it gets the neutral one, Λ = Σ_a Λ_a μ_a / Σ_a μ_a over the modes a
  /// that have one, which leaves its probability unchanged.
  template <class Hm, class Policy = Standard>
  requires MeasurementModel<Hm, State>
  [[nodiscard]] ImmUpdateReport<Hm::kDim, K> update(Belief& b, const Hm& h, const MeasVec<Hm, State>& z,
                                                    const std::array<MeasCov<Hm, State>, K>& R_per_mode,
                                                    Policy&& policy = {}) const {
    constexpr int M = Hm::kDim;
    using P = std::remove_cvref_t<Policy>;
    static_assert(PerModePolicies<P, K> || StatelessPolicy<P, M>,
                  "a policy with state (a gate's lock-out, an adaptive estimate) follows one "
                  "innovation stream: give a std::array of one per mode");
    ImmUpdateReport<M, K> report;
    for (auto& r : report.modes) {  // defined contents on every early return
      r.innovation = Vec<M>::Zero(z.size());
      r.S = Mat<M, M>::Zero(z.size(), z.size());
    }
    // Every input is checked before any mode runs, so no policy sees a rejected update.
    if (!is_valid(b)) return report;
    for (const auto& R : R_per_mode)
      if (!measurement_is_valid<M>(z, R, measurement_dim<Hm, State>(h))) return report;
    std::array<Gaussian<State>, K> posterior = b.modes;
    bool fused = false, failed = false;
    for (int j = 0; j < K; ++j) {
      if constexpr (PerModePolicies<P, K>) {
        report.modes[j] = filters_[j].update(posterior[j], h, z, R_per_mode[j], policy[j]);
      } else {
        report.modes[j] = filters_[j].update(posterior[j], h, z, R_per_mode[j], policy);
      }
      const Status s = report.modes[j].status;
      if (s == Status::InvalidInput) return report;
      fused |= s == Status::Accepted;
      failed |= s == Status::NumericalFailure;
    }
    if (!fused) {
      report.status = failed ? Status::NumericalFailure : Status::GatedOut;
      return report;
    }

    // Bayes' rule in log space, normalised by log-sum-exp: likelihoods of far-off modes
    // underflow exp() long before their logs lose precision.
    constexpr double kMinusInf = -std::numeric_limits<double>::infinity();
    Probabilities log_weight = Probabilities::Constant(kMinusInf);
    std::array<bool, K> has_likelihood{};
    double informed_mass = 0.0;
    for (int j = 0; j < K; ++j) {
      const Status s = report.modes[j].status;
      has_likelihood[j] = (s == Status::Accepted || s == Status::GatedOut) &&
                          log_gaussian_density(report.modes[j], report.log_likelihood(j));
      if (!has_likelihood[j]) continue;
      log_weight(j) = std::log(b.probabilities(j)) + report.log_likelihood(j);
      informed_mass += b.probabilities(j);
    }
    if (!(informed_mass > 0.0)) {
      report.status = Status::NumericalFailure;
      return report;
    }
    const double log_neutral = log_sum_exp(log_weight) - std::log(informed_mass);
    for (int j = 0; j < K; ++j) {
      if (has_likelihood[j]) continue;
      report.log_likelihood(j) = log_neutral;
      log_weight(j) = std::log(b.probabilities(j)) + log_neutral;
    }
    const Probabilities mu = floored((log_weight.array() - log_sum_exp(log_weight)).exp());
    if (!all_finite(mu)) {
      report.status = Status::NumericalFailure;
      return report;
    }
    b.modes = posterior;
    b.probabilities = mu;
    report.status = Status::Accepted;
    return report;
  }

 private:
  static constexpr double kSumTolerance = 1e-9;  // on Σ_j Π_ij and Σ_j μ_j

  // μ ← floor + (1 − K·floor) μ: a mixture with the uniform distribution that keeps Σ μ = 1
  // and, in floating point too, every μ_j >= floor.
  Probabilities floored(const Probabilities& mu) const {
    const double f = options_.probability_floor;
    return (Probabilities::Constant(f) + (1.0 - K * f) * mu).eval();
  }

  bool is_valid(const Belief& b) const {
    for (const auto& mode : b.modes)
      if (!belief_is_valid(mode)) return false;
    return all_finite(b.probabilities) && (b.probabilities.array() >= options_.probability_floor).all() &&
           std::abs(b.probabilities.sum() - 1.0) <= kSumTolerance;
  }

  // log N(ν; 0, S) = −½ (νᵀS⁻¹ν + log det S + m log 2π), with νᵀS⁻¹ν the report's NIS and
  // log det S = 2 Σ log L_ii from the Cholesky factor S = L Lᵀ.
  template <int M>
  static bool log_gaussian_density(const UpdateReport<M>& r, double& out) {
    Eigen::LLT<Mat<M, M>> llt(r.S.rows());
    if (!factor_llt(r.S, llt)) return false;
    const double log_det = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
    out = -0.5 * (r.nis + log_det + static_cast<double>(r.S.rows()) * std::log(2.0 * std::numbers::pi));
    return std::isfinite(out);
  }

  static double log_sum_exp(const Probabilities& a) {
    const double top = a.maxCoeff();
    return top + std::log((a.array() - top).exp().sum());
  }

  std::array<Filter, K> filters_;
  Transition transition_;
  ImmOptions options_;
};

// Imm{std::array{Kf{cv_low}, Kf{cv_high}}, transition}: std::array's size is a std::size_t.
template <class Filter, std::size_t K, class... Rest>
Imm(std::array<Filter, K>, Rest...) -> Imm<Filter, static_cast<int>(K)>;

}  // namespace uavkf
