#pragma once
// The thrust-stand CSV (Bitcraze's Crazyflie 2.1 sweep in ../shared/data/crazyflie_thrust_stand):
//   weight[g],pwm,vbat[V],rpm1,rpm2,rpm3,rpm4,v[V],i[A],p[W]
// weight in grams-force (converted to newtons, g0 = 9.80665 m/s²), rotor speeds in rpm
// (converted to rad/s). Malformed files: FormatError "FILE:LINE: reason".
#include <filesystem>

#include "uavkf/data/thrust_stand.hpp"
#include "uavkf/io/error.hpp"

namespace uavkf::io {

inline constexpr const char* kThrustStandHeader = "weight[g],pwm,vbat[V],rpm1,rpm2,rpm3,rpm4,v[V],i[A],p[W]";

ThrustStandSweep read_thrust_stand_csv(const std::filesystem::path& file);

}  // namespace uavkf::io
