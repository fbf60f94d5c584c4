#pragma once
// Fault-tolerant flight: the rotor-effectiveness estimate of fdi/rotor_effectiveness.hpp (the
// survey's [30], [35]) run online on the IMU and the ESCs' rotor speeds, its isolation
// (fdi::RotorFaultIsolator) deciding when a rotor has lost effectiveness, and the controller's
// mixer re-allocated to the estimate from then on (sim::RotorMixer::set_rotor_effectiveness:
// each rotor driven to the thrust it has left) — the estimate refreshed at every IMU sample
// while an alarm is on, the healthy rotors held at 1. An episode that ends (the rotor back
// within half the loss of the others) restores the nominal allocation.
#include <cmath>
#include <cstddef>
#include <vector>

#include "uavkf/fdi/rotor_effectiveness.hpp"
#include "uavkf/sim/closed_loop.hpp"
#include "uavkf/sim/imu.hpp"
#include "uavkf/sim/quadrotor.hpp"

namespace uavkf::control {

using sim::Vec3;
using sim::Vec4;

/// The vehicle as the rotor-effectiveness model knows it (mass, k_T, k_Q, inertia, geometry).
fdi::RotorCraft rotor_craft(const sim::QuadrotorParams& vehicle);

/// The IMU's noise per sample (its datasheet densities at its rate, its quantisation); the rest
/// of the estimator's noise from `rest`.
fdi::RotorEffectivenessNoise rotor_effectiveness_noise(const sim::ImuParams& imu,
                                                       fdi::RotorEffectivenessNoise rest = {});

struct FaultTolerantParams {
  fdi::RotorCraft craft;  ///< the controller's model of the vehicle
  fdi::RotorEffectivenessNoise noise;
  fdi::RotorEffectivenessMethod method = fdi::RotorEffectivenessMethod::TwoStage;
  fdi::RotorIsolationOptions isolation;
};

class FaultTolerantController final : public sim::Controller {
 public:
  FaultTolerantController(sim::Controller& inner, const FaultTolerantParams& p);

  Vec4 command(const sim::ControlInput& in) override;
  bool set_rotor_effectiveness(const Vec4& e) override { return inner_.set_rotor_effectiveness(e); }

  const std::vector<fdi::RotorFaultAlarm>& alarms() const { return isolator_.alarms(); }
  /// When the mixer was first re-allocated (NaN: never).
  double reallocated_at_s() const { return reallocated_s_; }

 private:
  sim::Controller& inner_;
  fdi::RotorEffectivenessEstimator estimator_;
  fdi::RotorFaultIsolator isolator_;
  std::size_t speed_index_ = 0;  // where the ESC speeds' track reached (fdi::RotorSpeedTrack)
  std::size_t imu_ = 0;
  bool reallocated_ = false;
  double reallocated_s_ = NAN;
};

}  // namespace uavkf::control
