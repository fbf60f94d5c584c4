#pragma once
// A thrust-stand sweep: the vehicle on a load cell, all rotors at one commanded PWM, each row
// the total thrust, the rotors' speeds and the pack's electrical power (the format of
// ../shared/data/crazyflie_thrust_stand, docs/data_formats.md).
#include <cstddef>
#include <string>
#include <vector>

#include "uavkf/core/types.hpp"

namespace uavkf {

struct ThrustStandSample {
  double thrust_n = 0.0;  ///< total of the rotors, from the load cell
  double pwm = 0.0;       ///< command, 0..65535
  Vec<4> rotor_speed_radps = Vec<4>::Zero();
  double voltage_v = 0.0;  ///< at the power meter
  double current_a = 0.0;
  double power_w = 0.0;  ///< electrical, from the pack (motors and electronics)
  std::size_t line = 0;  ///< of the file, for messages
};

struct ThrustStandSweep {
  std::string source;  ///< the file
  std::vector<ThrustStandSample> samples;
};

}  // namespace uavkf
