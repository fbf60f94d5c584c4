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
// drifts the SOC by I·t·ΔQ/Q² and biases the rest. Outside [0, 1] the estimator continues the
// OCV table's end slopes (the table clamps), so an SOC estimate or a UKF sigma point past either
// end still sees a voltage that moves with it; inside, the model is the simulator's.
//
// What the parameters need of the flight: R0 shows in every current change, but R1 and τ1 only
// in changes of the current that last about τ1 (the sag and its recovery); at a constant current
// R1 I is a constant voltage that an SOC offset explains as well (and a capacity error the
// slope). Measured with this estimator on 60 simulated flights (the adaptive UKF from the
// prior of tests/sysid/test_battery_soc.cpp): 18 s of waypoints and then hover gave R1 and C1
// within 11% and 17%, 21 flights of 60 with every parameter within 5% and 3σ; the shipped
// identify/battery_flight.toml, two rounds of 80 s of climbs and descents and 70 s of transit,
// within 9.4% and 7.2%, 43 of 60 (σ of R1 and C1 at the truth: 3.0% and 3.6% against 2.5% and 2.0%).
//
// A current sensor's zero error b is not in the state: in flight it drifts the SOC as a capacity
// error of b/Ī does (and shifts V by b·R0, a few mV, which an SOC offset of a few 0.01% also
// explains), so the two are not separable from V and I without a rest (motors off) in the log.
// The capacity estimate absorbs it (Q·Ī/(Ī − b)). Measured on 60 simulated flights with b = 0.3 A:
// the capacity +1.1% and R1 −2.2% against the same flights with b = 0 (R1 −3.2% ± 2.3% against
// −1.0% ± 2.4%); a state for b (prior σ 0.5 A) did not learn it (R1 −3.4%; not kept).
// The parameters are constant in the model (a random walk of σ per √s when asked: a pack
// warms and ages). Methods on the same samples:
//   coulomb counting  SOC integrated from the prior; nothing corrects it (the baseline);
//   EKF, UKF          the model above, R from the monitor's nominal voltage noise;
//   adaptive EKF/UKF  the same with R learned by Sage–Husa (filters/adaptive/sage_husa_noise.hpp),
//                     for a monitor whose noise is not what the datasheet says;
//   smoothed          any of the filters followed by the RTS backward pass (options.smooth).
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
  /// The RC pair's voltage at the first sample: mean 0, a pack that has rested (a log from
  /// before takeoff: V1 = R1 I_idle, a few mV). 0.1 V, once the default, let the start's SOC
  /// error be taken for V1 and R1 (60 flights: R1 up to 54% off, against 9.4% with 0.01 V).
  double v1_sigma_v = 0.01;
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
  /// Offline: after the forward pass, the Rauch–Tung–Striebel backward pass over every sample
  /// (filters/rts_smoother.hpp; the unscented form for the UKF), so `history` holds the SOC and
  /// parameters given the whole flight. At the last sample the smoothed belief is the filtered
  /// one, so `parameters` are unchanged. EKF and UKF only (std::invalid_argument otherwise).
  bool smooth = false;
};

/// The parameters, in this order: "SOC" (at the last sample), "R0", "R1", "C1", "capacity"
/// (coulomb counting: "SOC" only). Samples that are not finite, not after the previous one in time or
/// with a negative voltage are skipped (their count in `skipped`). Throws
/// std::invalid_argument for no usable sample or an invalid prior (names the field).
Identification identify_battery(std::span<const BatterySample> samples, const TheveninPrior& prior,
                                const BatteryEstimationOptions& options, std::size_t* skipped = nullptr);

}  // namespace uavkf::sysid
