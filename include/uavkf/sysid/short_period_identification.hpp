#pragma once
// Fixed-wing short-period derivatives C_Lα, C_Lδe, C_mα, C_mq, C_mδe from one flight record of
// δe, α (vane), q and a_z, by three estimators (the survey's [18]: Chowdhary & Jategaonkar
// 2010, Aerosp. Sci. Technol. 14(2), who compare EKF, UKF and the output-error method):
//
//   filters     joint state–parameter estimation: x = [α_a, q, θ], θ the derivatives as
//               random-walk states, the model of sim/fixed_wing_short_period.hpp (eq. 1, 2)
//               integrated by RK4 over each sample interval with δe held, and α, q, a_z fused
//               at every sample (EKF, its iterated form, UKF: the same two models).
//   output error Gauss–Newton with Levenberg–Marquardt damping on the weighted residuals of the
//               simulated outputs (Klein & Morelli, "Aircraft System Identification", 2006,
//               ch. 6), σ from the Cramér–Rao bound corrected for coloured residuals.
//   equation error recursive least squares (the survey's [13]) on eq. (1)–(2) rearranged to be
//               linear in the derivatives, C_L from a_z and C_m from the differenced q (Klein &
//               Morelli 2006, ch. 5), one RecursiveLeastSquares per equation; σ corrected for
//               coloured residuals. Needs no initial guess and no simulation, but is biased by
//               the sensors' noise in its regressors and 3–4 times less accurate than the
//               others (see EquationErrorOptions).
//
// The mass, geometry and flight condition are known; only the derivatives are estimated. The
// filters' state is α_a, the angle the vane measures and the forces depend on, so turbulence is
// process noise on α_a alone (see the simulator's header) and needs no gust state.
//
// Edge API: a record that is empty, has a non-finite value or time stamps that do not increase,
// a geometry that is not positive or a noise σ that is not positive throws std::invalid_argument
// naming the sample and field; a filter step that fails numerically throws std::runtime_error
// naming the sample. Neither leaves a partial result.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "uavkf/models/short_period.hpp"
#include "uavkf/sysid/identification.hpp"

namespace uavkf::sysid {

/// Independent Gaussian priors on the derivatives.
struct ShortPeriodPrior {
  ShortPeriodDerivatives mean;
  ShortPeriodDerivatives sigma;  ///< 1σ, > 0
};

/// A prior of 1σ = relative_sigma·|guess| around a guess.
ShortPeriodPrior relative_prior(const ShortPeriodDerivatives& guess, double relative_sigma = 0.5);

struct ShortPeriodFilterOptions {
  ShortPeriodSensorNoise noise;  ///< R = diag(σ²) of the α, q, a_z samples; each σ > 0
  /// Vertical turbulence (Dryden σ_w and scale L_w, m/s and m), modelled as white process noise
  /// on α_a: Dryden's H_w(s) = σ_w √T (1 + √3 T s)/(1 + T s)², T = L_w/V, tends to σ_w √(3/T)/s,
  /// so ẇ_g holds white noise of intensity 3σ_w²/T and α̇_a = … + ẇ_g/V gets the PSD
  /// 3σ_w²/(L_w V) rad²/s. That is ẇ_g's spectrum above 1/T (0.25 rad/s for L_w = 100 m at
  /// 25 m/s), where the short period lies; below, where it falls to 0, the white model
  /// overstates it. σ_w = 0: still air.
  double gust_sigma_mps = 0.0;
  double gust_length_m = 100.0;
  /// PSDs of unmodelled dynamics on α_a (rad²/s) and q (rad²/s³), added to the turbulence's.
  double alpha_model_psd_rad2ps = 1e-8;
  double q_model_psd_rad2ps3 = 1e-6;
  /// The derivatives' random walk, 1σ per √s as a fraction of the prior σ, for derivatives that
  /// drift with the flight condition. Constant ones need none: over 100 simulated flights the
  /// coverage is the same with 0 and with 1e-3 (which grows σ by 0.8% of the prior's in a
  /// minute), while 1e-2 already inflates σ (all five 95% intervals hold the truth in 92 of 100
  /// flights, against 0.95⁵ = 77 expected).
  double parameter_random_walk_per_sqrt_s = 1e-3;
  double initial_alpha_sigma_rad = 0.1;  ///< the prior on α_a (mean 0: trim) before the first sample
  double initial_q_sigma_radps = 0.5;    ///< and on q
  int iterations = 1;                    ///< EKF linearisations per update; > 1 is the iterated EKF
  double history_interval_s = 0.1;       ///< spacing of Identification::history
};

/// EKF (method "ekf", or "iekf" when options.iterations > 1) on the augmented state.
/// `truth`, when known (simulated data), is copied into each parameter.
Identification identify_short_period_ekf(std::span<const ShortPeriodMeasurement> record,
                                         const ShortPeriodGeometry& known_geometry,
                                         const ShortPeriodPrior& prior,
                                         const ShortPeriodFilterOptions& options,
                                         const std::optional<ShortPeriodDerivatives>& truth = std::nullopt);

/// UKF (method "ukf", Merwe-scaled sigma points, α = 1, β = 2, κ = 0) on the same augmented model.
Identification identify_short_period_ukf(std::span<const ShortPeriodMeasurement> record,
                                         const ShortPeriodGeometry& known_geometry,
                                         const ShortPeriodPrior& prior,
                                         const ShortPeriodFilterOptions& options,
                                         const std::optional<ShortPeriodDerivatives>& truth = std::nullopt);

struct OutputErrorOptions {
  ShortPeriodSensorNoise noise;  ///< the weights R⁻¹; each σ > 0
  int max_iterations = 50;
  double relative_cost_tolerance = 1e-9;  ///< stop when the cost falls by less than this fraction
  double finite_difference_step = 1e-4;   ///< central differences, relative to |θ_j|
  /// The lags of the residuals' autocorrelation the σ account for, s (see the .cpp): ~5 times
  /// the short period's decay time 1/(ζω_n) = 0.22 s covers the response to turbulence; 0
  /// gives the Cramér–Rao bound scaled by the residual variance, right for white residuals only.
  double residual_correlation_window_s = 1.0;
};

/// Output error (method "output_error"), started at `initial_guess`; the simulated outputs start
/// from the first sample's measured α and q. Every σ is +∞ when the record does not identify the
/// derivatives (a singular information matrix, e.g. no elevator input).
Identification identify_short_period_output_error(
    std::span<const ShortPeriodMeasurement> record, const ShortPeriodGeometry& known_geometry,
    const ShortPeriodDerivatives& initial_guess, const OutputErrorOptions& options,
    const std::optional<ShortPeriodDerivatives>& truth = std::nullopt);

/// Equation error (Klein & Morelli 2006, ch. 5) on models/short_period.hpp, which is written in
/// perturbations from trim (C_L_0, C_m_0 cancel) with unbiased sensors, so neither equation has an
/// intercept:
///   lift    C_L = −(m/(q̄S)) a_z                  = C_Lα α_a + C_Lδe δe            (eq. 2)
///   moment  C_m = (J_y/(q̄Sc̄)) (q_{k+1} − q_k)/Δt = C_mα ᾱ_a + C_mq (c̄/2V) q̄ + C_mδe δe_k
/// The moment equation is eq. (1)'s q̇ integrated over each sample interval, over which δe is
/// held: exact, with ᾱ_a and q̄ the interval means, taken of the cubic through the 4 samples
/// around the interval within the stretch over which δe is held (error (11/720)(ωΔt)⁴, 3.5e-5
/// at ω_n and 50 Hz; a δe that changes at every sample leaves the trapezoid, (ωΔt)²/12, 0.4%
/// at 50 Hz). So q̇ is the first difference of q at the interval's midpoint. A central
/// difference at the samples with (α_k, q_k, δe_k) instead averages δe over two intervals (a
/// half-sample lag of the input) and errs by (ωΔt)²/6: on noise-free data at 50 Hz it puts C_mq
/// off by −43% and C_mδe by −19% (−3% and −1% even with δe averaged), against 2.5e-5 here.
/// Both sides of each equation are then low-passed by the same zero-phase FIR filter h (a
/// Blackman-windowed sinc of cutoff low_pass_cutoff_hz): the equations are linear, so they hold
/// filtered exactly, while the sensors' white noise above the cutoff (a_z, α, and q, whose
/// difference is mostly noise) is removed. The derivative is thus the first difference of the
/// low-passed q. The first and last half kernel (2/f_c s) give no rows.
///
/// Bias: the regressors α_a and q are measured, so the estimate is biased (errors in variables;
/// Klein & Morelli 2006, ch. 5), to first order by −(XᵀX + N Σ_n)⁻¹ N Σ_n θ, Σ_n the covariance of
/// the regressors' filtered noise. The vane's dominates: σ_α² ‖h‖² (‖h‖² ≈ 2f_c Δt, the fraction
/// of white noise the filter passes) is 0.35% of var(α_a) on the shipped config's flight
/// (identify/fixed_wing.toml), which predicts C_Lα −0.38%, C_Lδe −1.4%, C_mα −0.41%, C_mq +0.23%,
/// C_mδe −0.04%; measured over 400 such flights −0.31, −1.3, −0.33, +0.06, −0.09% (0.8σ for C_Lα
/// and C_mα, ≤ 0.25σ for the others). σ does not include it. Without the filter it is 4–7 times
/// larger (C_Lα −2.3%, 5σ; C_mα −1.5%).
struct EquationErrorOptions {
  /// The rows' nominal σ: a_z's noise through the filter (lift), q's through the difference and
  /// the filter (moment); the regressors' noise is the bias above. Each σ > 0. The reported σ is
  /// rescaled by the residuals, so these set the RLS's weighting of the two equations' rows only.
  ShortPeriodSensorNoise noise;
  /// The low-pass's cutoff, Hz, > 0 (at or above the Nyquist frequency: no filtering). Its kernel
  /// spans ±2/f_c s, so the record needs 4/f_c s and 5 samples more. On the shipped config's
  /// flight (its 3-2-1-1 reaches ~3 Hz, the short period is 1.7 Hz; 400 flights) 3–4 Hz bias
  /// C_Lα and C_mα least, −0.3%; 6 Hz −0.5%, 10 Hz −0.8%, and 1.5 Hz, which cuts into the
  /// manoeuvres' band, −0.5% and −1.3%.
  double low_pass_cutoff_hz = 4.0;
  /// The lags of the residuals' autocorrelation the σ account for, s (as OutputErrorOptions'):
  /// the filter colours the residuals over ~1/f_c. 0 gives the RLS posterior scaled by the
  /// residual variance, right for white residuals only: 2.3 times too small or more here. Over
  /// 400 flights 0.5–4 s give σ within 5% of each other, the normalised errors' spread 1.02–1.11.
  double residual_correlation_window_s = 2.0;
  /// The RLS prior N(0, σ²I) on the derivatives: diffuse, so the estimate is the least-squares
  /// one (to 5e-7 relative on a 20 s flight at 50 Hz); a derivative the record does not excite
  /// keeps it (estimate 0, σ this).
  double prior_sigma = 100.0;
  double history_interval_s = 0.1;  ///< spacing of Identification::history
};

/// The equation-error regression of a record: each equation's filtered rows y = φᵀθ + v.
template <int P>
struct EquationErrorRows {
  Eigen::Matrix<double, Dynamic, P> regressors;  ///< one φᵀ per row
  Eigen::VectorXd response;                      ///< y, the non-dimensional coefficient
  std::vector<std::size_t> complete_at;          ///< index of the record sample completing the row
  double sigma = 0.0;                            ///< nominal σ of v (EquationErrorOptions::noise)
};
struct ShortPeriodEquationErrorRegression {
  EquationErrorRows<2> lift;    ///< φ = (α_a, δe), θ = (C_Lα, C_Lδe)
  EquationErrorRows<3> moment;  ///< φ = (ᾱ_a, (c̄/2V) q̄, δe), θ = (C_mα, C_mq, C_mδe)
};

/// The rows identify_short_period_equation_error fuses (for batch fits, plots and tests). Throws
/// std::invalid_argument as the estimators do, and when the record is too short for the kernel.
ShortPeriodEquationErrorRegression short_period_equation_error_regression(
    std::span<const ShortPeriodMeasurement> record, const ShortPeriodGeometry& known_geometry,
    const EquationErrorOptions& options);

/// Equation error by recursive least squares (method "rls"): the lift rows into a
/// RecursiveLeastSquares<2>, the moment rows into a RecursiveLeastSquares<3>, in the order the
/// record completes them. σ: the posterior with the data's information re-weighted by the
/// residuals' autocorrelation (Klein & Morelli 2006, ch. 5), P (P₀⁻¹ + Σ_l w_l R̂(l) Σ_k φ_k φ_{k+l}ᵀ
/// /σ⁴) P, P the RLS posterior; = P when the residuals are white of the nominal σ. The history,
/// from the first sample at which both equations have more rows than derivatives, is the RLS
/// estimate and its posterior scaled by the running residual variance (white: the final σ adds
/// the coloured-residual correction).
Identification identify_short_period_equation_error(
    std::span<const ShortPeriodMeasurement> record, const ShortPeriodGeometry& known_geometry,
    const EquationErrorOptions& options, const std::optional<ShortPeriodDerivatives>& truth = std::nullopt);

}  // namespace uavkf::sysid
