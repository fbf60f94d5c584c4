#pragma once
// Shared checks for every filter's predict(): the time step must be finite and non-negative,
// the belief well formed, and the result finite, or the belief stays as it was.
#include <cmath>

#include "uavkf/filters/measurement_update.hpp"

namespace uavkf {

template <class Belief> bool prediction_input_is_valid(const Belief& b, double dt) {
  return std::isfinite(dt) && dt >= 0.0 && belief_is_valid(b);
}

}  // namespace uavkf
