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
//
// The mass, geometry and flight condition are known; only the derivatives are estimated. The
// filters' state is α_a, the angle the vane measures and the forces depend on, so turbulence is
// process noise on α_a alone (see the simulator's header) and needs no gust state.
//
// Edge API: a record that is empty, has a non-finite value or time stamps that do not increase,
// a geometry that is not positive or a noise σ that is not positive throws std::invalid_argument
// naming the sample and field; a filter step that fails numerically throws std::runtime_error
// naming the sample. Neither leaves a partial result.
#include <optional>
#include <span>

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

}  // namespace uavkf::sysid
