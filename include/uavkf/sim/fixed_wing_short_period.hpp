#pragma once
// Simulated flight tests of the fixed-wing short-period model (models/short_period.hpp has the
// equations and the survey's [18]): elevator manoeuvres (3-2-1-1, doublets), turbulence and
// sensor noise, from trim.
//
// Turbulence: the vertical Dryden component of sim/wind.hpp (MIL-F-8785C / MIL-HDBK-1797,
// low-altitude model, frozen field at the airspeed), sampled at the integration rate and linear
// between samples.
#include <cmath>
#include <cstdint>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "uavkf/models/short_period.hpp"
#include "uavkf/sim/wind.hpp"

namespace uavkf::sim {

/// Elevator test inputs (Klein & Morelli, "Aircraft System Identification", 2006, ch. 9): a
/// 3-2-1-1 is pulses of 3Δ, 2Δ, Δ, Δ of alternating sign (+ − + −), a doublet +Δ −Δ, a step
/// +amplitude from start_s on.
enum class ElevatorInput { Step, Doublet, ThreeTwoOneOne };

struct ElevatorManoeuvre {
  ElevatorInput input = ElevatorInput::ThreeTwoOneOne;
  double start_s = 1.0;
  double pulse_width_s = 0.15;  ///< Δ; unused by a step
  double amplitude_rad = 0.05;  ///< > 0: trailing edge down first
};

/// The superposed manoeuvres' deflection at t_s, rad.
double elevator_deflection_rad(std::span<const ElevatorManoeuvre> manoeuvres, double t_s);

struct ShortPeriodFlightParams {
  ShortPeriodAircraft aircraft;
  std::vector<ElevatorManoeuvre> manoeuvres;
  double duration_s = 60.0;
  /// RK4 rate; an integer multiple of the sample rate. ω_n·dt = 0.05 at 200 Hz: the integration
  /// error is ≲ 1e-6 of the response (1e-8 rad after a 0.05 rad step; tests/sysid).
  double physics_rate_hz = 200.0;
  /// Sample rate of δe and the sensors. δe is commanded at this rate (a flight computer's
  /// update) and held between samples, so the recorded δe is exactly the input.
  double sample_rate_hz = 100.0;
  ShortPeriodSensorNoise noise;
  DrydenTurbulence turbulence;  ///< W20 = 0 (the default) is still air
  double altitude_m = 100.0;    ///< above ground: sets the Dryden scale L_w
  std::uint64_t seed = 1;       ///< sensor noise; the turbulence draws from a seed derived from it
};

struct ShortPeriodTruth {
  double t_s = 0.0;
  double alpha_rad = 0.0;       ///< α, of the body against the inertial flight path
  double alpha_aero_rad = 0.0;  ///< α_a = α + w_g/V
  double q_radps = 0.0;
  double vertical_gust_mps = 0.0;  ///< w_g, up
};

struct ShortPeriodFlight {
  std::vector<ShortPeriodMeasurement> measured;
  std::vector<ShortPeriodTruth> truth;  ///< at the same times
};

/// Integrates eq. (1) from trim (α_a = q = 0 at t = 0) and samples round(duration·rate) times
/// from t = 0. Deterministic for a seed. Throws std::invalid_argument naming the field on a
/// non-positive mass, S, c̄, J_y, V, ρ, rate or duration, a physics rate that is not a multiple
/// of the sample rate, a negative σ, or bad turbulence parameters (sim/wind.hpp).
ShortPeriodFlight simulate_short_period(const ShortPeriodFlightParams& params);

}  // namespace uavkf::sim
