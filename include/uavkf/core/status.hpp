#pragma once
// Failure on the hot path is a value, never an exception or a NaN (STYLE.md 7).
#include <cstdint>
#include <string_view>

namespace uavkf {

enum class Status : std::uint8_t {
  Accepted,          ///< the step was applied to the belief
  GatedOut,          ///< the correction policy rejected the measurement; belief unchanged
  InvalidInput,      ///< NaN/Inf, wrong size or a negative time step; belief unchanged
  NumericalFailure,  ///< a factorisation failed or a result was not finite; belief unchanged
  OutsideValidity,   ///< a valid sample outside where its model holds (a range beyond the
                     ///< sensor's limits, too much tilt, no ground reference); belief unchanged
};

constexpr std::string_view to_string(Status s) {
  switch (s) {
    case Status::Accepted:
      return "accepted";
    case Status::GatedOut:
      return "gated out";
    case Status::InvalidInput:
      return "invalid input";
    case Status::NumericalFailure:
      return "numerical failure";
    case Status::OutsideValidity:
      return "outside validity";
  }
  return "unknown";
}

}  // namespace uavkf
