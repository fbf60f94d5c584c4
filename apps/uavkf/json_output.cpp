#include "json_output.hpp"

namespace uavkf::app {
namespace {

nlohmann::ordered_json to_json(const FilterResult& r) {
  return {{"filter", r.filter}, {"rmse", r.rmse},   {"nees", r.nees},
          {"nis", r.nis},       {"ns_per_step", r.ns_per_step}, {"rejected", r.rejected}};
}

nlohmann::ordered_json to_json(const CaseResult& c) {
  nlohmann::ordered_json results = nlohmann::ordered_json::array();
  for (const FilterResult& r : c.results) results.push_back(to_json(r));
  return {{"name", c.name}, {"runs", c.runs}, {"steps", c.steps}, {"results", results}};
}

}  // namespace

nlohmann::ordered_json to_json(const std::vector<CaseResult>& cases) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const CaseResult& c : cases) out.push_back(to_json(c));
  return {{"cases", out}};
}

}  // namespace uavkf::app
