// The TOML readers on arbitrary text: a scenario, an identification config and a comparison
// suite (which resolves its flights against the scenario folder): their own error or a value,
// nothing else.
#include <cstdint>

#include "fuzz_input.hpp"
#include "scenario/identification_config.hpp"
#include "scenario/scenario.hpp"
#include "suite.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(uavkf::fuzz::text(data, size));
  try {
    (void)uavkf::scenario::parse_scenario(text, "input.toml");
  } catch (const uavkf::scenario::ScenarioError&) {
  }
  try {
    (void)uavkf::scenario::parse_identification_config(text, "input.toml", UAVKF_SCENARIO_DIR);
  } catch (const uavkf::scenario::ScenarioError&) {
  }
  try {
    (void)uavkf::app::parse_suite(text, "input.toml", UAVKF_SCENARIO_DIR);
  } catch (const uavkf::app::SuiteError&) {
  }
  return 0;
}
