#pragma once
// Guaranteed-cost (variance-bounding) Kalman filter for a linear system with norm-bounded
// parameter uncertainty, the problem of Xie, Soh & de Souza, "Robust Kalman filtering for
// uncertain discrete-time systems", IEEE TAC 39(6), 1994:
//
//   x_k+1 = (A + H1 F_k E) x_k + w_k,   z_k = (C + H2 F_k E) x_k + v_k,   F_kᵀ F_k ≤ I,
//
// w ~ N(0, Q), v ~ N(0, R) independent of each other, of x_0 and of F. F_k is unknown; it may
// vary with k and even depend on the state (not on the current noise). The filter runs the
// nominal model, x̂ ← A x̂ and x̂ ← x̂ + K (z − C x̂), and chooses K so that P ≥ E[e eᵀ]
// (e = x − x̂) for every admissible F: P bounds the error second moment, bias included; it is
// not a covariance. The bound is derived below from two elementary inequalities; it is not the
// Riccati-equation design of the paper. Because F_k may depend on the state, E[(F u)(F u)ᵀ] is
// bounded by E‖u‖² I; were F_k known to be deterministic, λmax(E X Eᵀ) could replace
// τ = tr(E X Eᵀ) below, a tighter bound when P > 1.
//
// Derivation. For vectors a, b and any ε > 0,
//   (a + b)(a + b)ᵀ ≤ (1 + ε) a aᵀ + (1 + 1/ε) b bᵀ        (expand (√ε a − b/√ε)(…)ᵀ ≥ 0),
// and for u = E x, (F u)(F u)ᵀ ≤ ‖F u‖² I ≤ ‖u‖² I, so with X ≥ E[x xᵀ],
// E[(F u)(F u)ᵀ] ≤ τ I, τ = tr(E X Eᵀ). The noise is zero-mean and independent of (x, e, F),
// so its cross terms vanish, and K depends on (P, X) only, never on the data, so it leaves
// the expectation. Then
//   predict  e⁺ = A e + H1 F E x + w:   P⁺ = (1+ε) A P Aᵀ + (1+1/ε) τ H1 H1ᵀ + Q,
//            x⁺ = A x + H1 F E x + w:   X⁺ = (1+ε') A X Aᵀ + (1+1/ε') τ H1 H1ᵀ + Q,
//   update   e⁺ = (I − KC) e − K H2 F E x − K v:
//            P⁺ = (1+ε) (I − KC) P (I − KC)ᵀ + (1+1/ε) τ K H2 H2ᵀ Kᵀ + K R Kᵀ,  X unchanged.
// For fixed K and ε each right-hand side is non-decreasing in (P, X) in the Loewner order
// (congruences and τ are), so E[e eᵀ] ≤ P and E[x xᵀ] ≤ X hold at every step by induction
// from x̂_0 = x_0, P_0, X_0 = P_0 + x_0 x_0ᵀ, whatever ε > 0 is chosen at each step: ε only
// sets how tight the bound is. Only the diagonal blocks of the second moment of [x; e] enter
// these recursions, so the cross block is not tracked, and X is not inflated by (1 + ε) at an
// update, as the x-block of a joint bound on [x; e] would be.
//
// Choosing ε. tr((1+ε) X + (1+1/ε) Y) is minimal at ε = √(tr Y / tr X) (the trace rule),
// where it equals (√tr X + √tr Y)²; a zero trace means a zero term (both are PSD), which is
// then dropped (ε → 0 or ∞). Predict uses the rule for P⁺ and for X⁺. In the update, for a
// fixed ε the trace of P⁺ is minimised by
//   K = (1+ε) P Cᵀ S_ε⁻¹,   S_ε = (1+ε) C P Cᵀ + (1+1/ε) τ H2 H2ᵀ + R,
// and ε is found by a 1-D search. With α = 1/(1+ε) ∈ (0, 1), tr P⁺ = a/α + b/(1−α) + c for
// a = tr((I − KC) P (I − KC)ᵀ), b = τ tr(K H2 H2ᵀ Kᵀ), c = tr(K R Kᵀ), each a convex quadratic
// in K; so tr P⁺ is jointly convex in (K, α) (quadratic-over-linear) and its minimum over K is
// convex in α. By the envelope theorem that minimum falls as ε grows exactly while the trace
// rule for the current K, √(b/a), exceeds ε: the search is for the root of
// log √(b/a) − log ε over log ε ∈ [log 1e-9, log 1e9], bracketed from the rule applied to S_ε
// and refined by regula falsi (Illinois variant). The optimum often lies at an end: ε → ∞ (a
// large prior beside an invertible C: trust the measurement) or ε → 0 (K H2 → 0: the
// measurement is worth less than its uncertainty); the ends stand in for these limits.
// The innovation ν = C e + H2 F E x + v obeys the same inequality, so the report's
// S = (1+ε) C P Cᵀ + (1+1/ε) τ H2 H2ᵀ + R (with its own trace-optimal ε) bounds E[ν νᵀ], and
// E[νᵀ S⁻¹ ν] ≤ dim z.
// With τ H1 = 0 and τ H2 = 0 every ε-term vanishes and the filter is the Kalman filter.
#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Cholesky>

#include "uavkf/core/numerics.hpp"
#include "uavkf/core/status.hpp"
#include "uavkf/core/types.hpp"
#include "uavkf/core/update_report.hpp"

namespace uavkf {

/// The uncertain system, [ΔA_k; ΔC_k] = [H1; H2] F_k E with F_kᵀ F_k ≤ I. Sizes: N states,
/// M measurements, P uncertainty channels. Matrices are per step (discrete time).
template <int N, int M, int P>
struct UncertainLinearSystem {
  Mat<N, N> A;   ///< nominal transition
  Mat<M, N> C;   ///< nominal observation
  Mat<N, N> Q;   ///< process noise covariance
  Mat<M, M> R;   ///< measurement noise covariance, positive definite
  Mat<N, P> H1;  ///< how the uncertainty enters the dynamics
  Mat<M, P> H2;  ///< how the uncertainty enters the observation
  Mat<P, N> E;   ///< the state combination the uncertainty acts on
};

template <int N>
struct GuaranteedCostBelief {
  Vec<N> mean;            ///< x̂
  Mat<N, N> error_bound;  ///< P ≥ E[e eᵀ], e = x − x̂, for every admissible F
  Mat<N, N> state_bound;  ///< X ≥ E[x xᵀ] of the true state (sets the uncertainty size τ)

  /// The prior x ~ N(x0, P0) with x̂ = x0: E[e eᵀ] = P0 and E[x xᵀ] = P0 + x0 x0ᵀ exactly.
  static GuaranteedCostBelief from_prior(const Vec<N>& x0, const Mat<N, N>& P0) {
    return {x0, P0, P0 + x0 * x0.transpose()};
  }
  /// The error-covariance bound P (the filter's counterpart of a Gaussian's covariance).
  const Mat<N, N>& covariance() const { return error_bound; }
};

namespace detail {

// The weights (1 + ε, 1 + 1/ε) minimising (1+ε) x + (1+1/ε) y over ε > 0 for the traces
// x, y ≥ 0 of two PSD terms. A term with zero trace is the zero matrix: it gets weight 0 and
// the other weight 1 (the limit ε → 0 or ∞), so a vanishing uncertainty term drops out exactly.
struct SplitWeights {
  double first = 1.0;
  double second = 0.0;
};

inline SplitWeights trace_optimal_weights(double x, double y) {
  if (!(y > 0.0)) return {1.0, 0.0};
  if (!(x > 0.0)) return {0.0, 1.0};
  const double sx = std::sqrt(x), sy = std::sqrt(y);
  return {(sx + sy) / sx, (sx + sy) / sy};
}

// (1+ε) X + (1+1/ε) Y with the trace-optimal ε.
template <int N>
Mat<N, N> trace_optimal_sum(const Mat<N, N>& X, const Mat<N, N>& Y) {
  const SplitWeights w = trace_optimal_weights(X.trace(), Y.trace());
  return w.first * X + w.second * Y;
}

}  // namespace detail

template <int N, int M, int P>
class GuaranteedCostKf {
  static_assert(N > 0 && M > 0 && P > 0, "fixed sizes only: the filter never allocates");

 public:
  using System = UncertainLinearSystem<N, M, P>;
  using Belief = GuaranteedCostBelief<N>;

  /// The search for ε in update(): log ε ranges over [log kEpsMin, log kEpsMax], and the
  /// regula falsi stops when the rule and ε, or the ends of its bracket, agree to
  /// kSearchTolerance in log ε, or after kMaxSearchSteps steps. The bound is valid at every ε;
  /// these only set how close to the tightest one it gets.
  static constexpr double kEpsMin = 1e-9;
  static constexpr double kEpsMax = 1e9;
  static constexpr double kSearchTolerance = 1e-6;
  static constexpr int kMaxSearchSteps = 50;

  System system;

  explicit GuaranteedCostKf(System s) : system(std::move(s)) {}

  /// x̂ ← A x̂, and the bounds P, X by the trace-optimal predict inequality.
  [[nodiscard]] Status predict(Belief& b) const {
    if (!is_finite(b)) return Status::InvalidInput;
    const auto& A = system.A;
    const Mat<N, N> U = uncertainty_size(b) * system.H1 * system.H1.transpose();
    Mat<N, N> P_new = detail::trace_optimal_sum<N>(A * b.error_bound * A.transpose(), U) + system.Q;
    Mat<N, N> X_new = detail::trace_optimal_sum<N>(A * b.state_bound * A.transpose(), U) + system.Q;
    symmetrize(P_new);
    symmetrize(X_new);
    const Vec<N> mean = A * b.mean;
    if (!all_finite(P_new) || !all_finite(X_new) || !all_finite(mean)) return Status::NumericalFailure;
    b = {mean, P_new, X_new};
    return Status::Accepted;
  }

  /// x̂ ← x̂ + K (z − C x̂) with the gain and ε minimising the trace of the bound P⁺. The
  /// report's S bounds E[ν νᵀ], so nis = νᵀ S⁻¹ ν has expectation at most M.
  [[nodiscard]] UpdateReport<M> update(Belief& b, const Vec<M>& z) const {
    UpdateReport<M> report;
    report.innovation.setZero();
    report.S.setZero();
    if (!is_finite(b) || !all_finite(z)) return report;  // Status::InvalidInput
    report.status = Status::NumericalFailure;            // until the step succeeds

    const Terms t = terms(b);
    report.innovation = z - system.C * b.mean;
    report.S = detail::trace_optimal_sum<M>(t.CPCt, t.U) + system.R;
    symmetrize(report.S);
    Eigen::LLT<Mat<M, M>> S_llt;
    if (!factor_llt(report.S, S_llt)) return report;
    report.nis = S_llt.matrixL().solve(report.innovation).squaredNorm();  // ‖L⁻¹ν‖²
    report.iterations = 1;  // one linearisation: the model is linear

    Gain g;
    if (!(t.U.trace() > 0.0)) {
      if (!gain(t, {1.0, 0.0}, g)) return report;  // no uncertainty: the Kalman gain
    } else {
      double s = 0.0;
      if (!search_log_eps(t, s) || !gain_at_log_eps(t, s, g)) return report;
    }
    const Vec<N> mean = b.mean + g.K * report.innovation;
    if (!all_finite(g.posterior) || !all_finite(mean)) return report;
    b.mean = mean;
    b.error_bound = g.posterior;
    report.weight = 1.0;
    report.status = Status::Accepted;
    return report;
  }

 private:
  // The ε-independent pieces of an update.
  struct Terms {
    const Mat<N, N>& prior;  // P
    Mat<M, N> CP;            // C P
    Mat<M, M> CPCt;          // C P Cᵀ
    Mat<M, M> U;             // τ H2 H2ᵀ
  };
  // The gain for one ε and the bound it gives, P⁺ = (1+ε) a_term + (1+1/ε) b_term + K R Kᵀ.
  struct Gain {
    Mat<N, M> K;
    Mat<N, N> posterior;  // P⁺
    double a = 0.0;       // tr a_term = tr((I − KC) P (I − KC)ᵀ)
    double b = 0.0;       // tr b_term = τ tr(K H2 H2ᵀ Kᵀ)
  };

  static bool is_finite(const Belief& b) {
    return all_finite(b.mean) && all_finite(b.error_bound) && all_finite(b.state_bound);
  }
  // τ = tr(E X Eᵀ) ≥ E‖E x‖².
  double uncertainty_size(const Belief& b) const {
    return (system.E * b.state_bound * system.E.transpose()).trace();
  }
  Terms terms(const Belief& b) const {
    Terms t{b.error_bound, system.C * b.error_bound, {}, {}};
    t.CPCt = t.CP * system.C.transpose();
    t.U = uncertainty_size(b) * system.H2 * system.H2.transpose();
    return t;
  }

  // K = (1+ε) P Cᵀ S_ε⁻¹ and P⁺ for the weights w = (1+ε, 1+1/ε); false if S_ε is not PD.
  bool gain(const Terms& t, detail::SplitWeights w, Gain& g) const {
    Mat<M, M> S = w.first * t.CPCt + w.second * t.U + system.R;
    symmetrize(S);
    Eigen::LLT<Mat<M, M>> S_llt;
    if (!factor_llt(S, S_llt)) return false;
    g.K = w.first * S_llt.solve(t.CP).transpose();  // S and P symmetric
    const Mat<N, N> IKC = Mat<N, N>::Identity() - g.K * system.C;
    const Mat<N, N> a_term = IKC * t.prior * IKC.transpose();
    const Mat<N, N> b_term = g.K * t.U * g.K.transpose();
    g.posterior = w.first * a_term + w.second * b_term + g.K * system.R * g.K.transpose();
    symmetrize(g.posterior);
    g.a = a_term.trace();
    g.b = b_term.trace();
    return true;
  }
  bool gain_at_log_eps(const Terms& t, double s, Gain& g) const {
    const double eps = std::exp(s);
    return gain(t, {1.0 + eps, 1.0 + 1.0 / eps}, g);
  }
  // log of the ε the trace rule picks for this gain, √(b / a), minus s = log ε: positive when
  // a larger ε lowers tr P⁺. Clamped to the interval; 0 when the rule is indifferent (a = b = 0).
  static double rule_excess(const Gain& g, double s) {
    if (!(g.a > 0.0) && !(g.b > 0.0)) return 0.0;
    const double eps = g.a > 0.0 ? std::sqrt(std::max(g.b, 0.0) / g.a) : kEpsMax;
    return std::log(std::clamp(eps, kEpsMin, kEpsMax)) - s;
  }

  // The s = log ε minimising tr P⁺: the root of rule_excess, which falls through zero there
  // (header comment). False if some S_ε is not positive definite.
  bool search_log_eps(const Terms& t, double& s_best) const {
    const double s_min = std::log(kEpsMin), s_max = std::log(kEpsMax);
    Gain g;
    const auto excess = [&](double s, double& f) {
      if (!gain_at_log_eps(t, s, g)) return false;
      f = rule_excess(g, s);
      return true;
    };
    // Start from the rule applied to S_ε (it needs no gain) and step towards the root,
    // doubling the step, until it is bracketed or the end of the interval is reached.
    const double s0 = 0.5 * std::log(t.U.trace() / std::max(t.CPCt.trace(), 0.0));
    double near = std::clamp(s0, s_min, s_max), f_near = 0.0;
    if (!excess(near, f_near)) return false;
    s_best = near;
    if (f_near == 0.0) return true;
    const double dir = f_near > 0.0 ? 1.0 : -1.0;
    const double end = dir > 0.0 ? s_max : s_min;
    double far = near, f_far = f_near;
    for (double step = 1.0; f_far * dir > 0.0; step *= 2.0) {
      if (far == end) {  // the optimum is the limit ε → 0 or ∞
        s_best = end;
        return true;
      }
      near = far;
      f_near = f_far;
      far = dir > 0.0 ? std::min(far + step, end) : std::max(far - step, end);
      if (!excess(far, f_far)) return false;
    }
    // Regula falsi on [near, far] with the Illinois modification: an end kept twice in a row
    // has its value halved, so both ends converge.
    double s1 = near, f1 = f_near, s2 = far, f2 = f_far;
    int kept = 0;  // +1: the last step kept s1; −1: it kept s2
    for (int step = 0; step < kMaxSearchSteps; ++step) {
      s_best = (s1 * f2 - s2 * f1) / (f2 - f1);
      double f = 0.0;
      if (!excess(s_best, f)) return false;
      if (std::abs(f) <= kSearchTolerance || std::abs(s2 - s1) <= kSearchTolerance) break;
      if ((f > 0.0) == (f2 > 0.0)) {
        s2 = s_best;
        f2 = f;
        if (kept == +1) f1 *= 0.5;
        kept = +1;
      } else {
        s1 = s_best;
        f1 = f;
        if (kept == -1) f2 *= 0.5;
        kept = -1;
      }
    }
    return true;
  }
};

}  // namespace uavkf
