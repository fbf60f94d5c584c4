#pragma once
// Battery state of charge with the pack's Thevenin parameters, from the battery monitor's
// voltage and current (the survey's [20], an adaptive KF on an equivalent-circuit model).
// The pack model is the simulator's (sim/battery.hpp, after Plett 2015, ch. 2): with the
// measured discharge current I held over a step Δt,
//   SOC⁺ = SOC − I Δt / (3600 Q),   V1⁺ = a V1 + (1 − a) R1 I,   a = exp(−Δt / τ1),
//   V    = n·OCV(SOC) − I R0 − V1                                   (the measurement)
// and the estimator's state is x = [SOC, V1, ln R0, ln R1, ln τ1, ln Q] (τ1 = R1 C1): the
// resistances, the time constant and the capacity are estimated as logarithms, so they stay
// positive however the filter steps, and C1 = τ1 / R1 is reported with its σ by the delta
// method. Q is there because a pack that has aged is the usual case, and a wrong Q left out
// drifts the SOC by I·t·ΔQ/Q² and biases the rest. A current sensor's zero error b is not in
// the state: in flight it drifts the SOC as a capacity error of b/Ī does (and shifts V by
// b·R0, a few mV, which an OCV offset of a few 0.01% SOC also explains), so the two are not
// separable from V and I; the capacity estimate absorbs it (Q·Ī/(Ī − b)). Tried while this was
// built (not kept as a test): with b = 0.3 A, a state for b stayed at its prior σ (0.49 of 0.5 A).
// The parameters are constant in the model (a random walk of σ per √s when asked: a pack
// warms and ages). Methods on the same samples:
//   coulomb counting  SOC integrated from the prior; nothing corrects it (the baseline);
//   EKF, UKF          the model above, R from the monitor's nominal voltage noise;
//   adaptive EKF/UKF  the same with R learned by Sage–Husa (filters/adaptive/sage_husa_noise.hpp),
//                     for a monitor whose noise is not what the datasheet says.
// The current sensor's noise σ_I enters as process noise (SOC by σ_I Δt/3600Q, V1 by
// (1 − a) R1 σ_I) and as measurement noise (R0 σ_I).
#include <span>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/data/ocv_table.hpp"
#include "uavkf/sysid/identification.hpp"

namespace uavkf::sysid {

/// A prior for a positive parameter: its median and the σ of its logarithm (0.5: a factor
/// e^0.5 = 1.65 either side at 1σ).
struct LogNormalPrior {
  double median = 1.0;
  double log_sigma = 0.5;
};

/// What the estimator is told about the pack (the parameters it estimates start at their priors).
struct TheveninPrior {
  int cells = 4;
  LogNormalPrior capacity_ah{5.0, 0.15};  ///< around the rated capacity (an aged pack has less)
  OcvTable ocv;                           ///< per cell (the cell's datasheet curve)
  double soc = 0.7;                       ///< prior mean of the SOC at the first sample
  double soc_sigma = 0.3;
  double v1_sigma_v = 0.1;  ///< the RC pair's voltage at the first sample: mean 0
  LogNormalPrior r0_ohm{0.02, 0.7};
  LogNormalPrior r1_ohm{0.02, 0.7};
  LogNormalPrior tau1_s{20.0, 0.7};
  double voltage_sigma_v = 0.02;       ///< the monitor's nominal voltage noise, 1σ per sample
  double current_sigma_a = 0.1;        ///< its current noise
  double parameter_random_walk = 0.0;  ///< σ of each log-parameter's random walk per √s
};

enum class BatteryMethod { CoulombCounting, Ekf, Ukf };

struct BatteryEstimationOptions {
  BatteryMethod method = BatteryMethod::Ekf;
  bool adaptive_noise = true;          ///< R by Sage–Husa (the adaptive EKF / UKF)
  double sage_husa_forgetting = 0.99;  ///< b of the adaptive R (≈ 100 samples of memory)
  /// The adaptive EKF holds the nominal R this long from the first sample: while the prior's
  /// SOC error is being corrected, ν νᵀ − Pzz says nothing about R (and the first samples
  /// weigh most in R̂), which made one flight in three diverge (tests/sysid/test_battery_soc.cpp).
  double adaptation_delay_s = 20.0;
  int iterations = 1;             ///< measurement linearisations per update (> 1: iterated EKF)
  double history_period_s = 1.0;  ///< one convergence row per period
};

/// The parameters, in this order: "SOC" (at the last sample), "R0", "R1", "C1", "capacity"
/// (coulomb counting: "SOC" only). Samples that are not finite, not after the previous one in time or
/// with a negative voltage are skipped (their count in `skipped`). Throws
/// std::invalid_argument for no usable sample or an invalid prior (names the field).
Identification identify_battery(std::span<const BatterySample> samples, const TheveninPrior& prior,
                                const BatteryEstimationOptions& options, std::size_t* skipped = nullptr);

}  // namespace uavkf::sysid
