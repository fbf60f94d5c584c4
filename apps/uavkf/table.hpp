#pragma once
// Human-readable output of `uavkf demo`: one table per case.
#include <cstdio>

#include "results.hpp"

namespace uavkf::app {

void print_table(std::FILE* out, const CaseResult& result);

}  // namespace uavkf::app
