#include "suite.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "campaign.hpp"
#include "control_cases.hpp"
#include "fdi_cases.hpp"
#include "identification_cases.hpp"
#include "scenario/identification_config.hpp"
#include "scenario/scenario.hpp"
#include "scenario/toml_table.hpp"
#include "tracking_cases.hpp"
#include "uavkf/io/input_file.hpp"

namespace uavkf::app {
namespace {

using Table = scenario::TomlTable<SuiteError>;

// A regular file (not a directory, FIFO or device) of at most 8 MiB, or io::FormatError.
std::string file_text(const std::filesystem::path& file) { return io::read_text_file(file); }

// KEY = "FILE" (relative to the suite) or a [scenario.KEY] table: its TOML text, where it came
// from, and the folder its own relative paths start from.
struct Embedded {
  std::string text, source;
  std::filesystem::path dir;
};
Embedded file_or_table(Table& t, const std::string& key, const std::string& what,
                       const std::filesystem::path& base_dir, const std::string& scenario_name) {
  const toml::node* node = t.get(key);
  if (node && node->is_table()) {
    std::ostringstream text;
    text << *node->as_table();
    return {text.str(), fmt::format("{}: scenario '{}': {}", t.source_name(), scenario_name, key), base_dir};
  }
  if (node && node->is_string()) {
    const std::filesystem::path file = base_dir / *node->value<std::string>();
    try {
      return {file_text(file), file.string(), file.parent_path()};
    } catch (const io::FormatError& e) {
      t.fail(node, key, std::string(e.what()) + "; expected " + what);
    }
  }
  t.fail(node, key,
         "expected " + what + " (a path, relative to the suite) or a [scenario." + key + "] table");
}

// identify = "FILE" or [scenario.identify]: the config, checked now (a bad one fails the suite,
// not the campaign's first run).
void identification_of(Table& t, const std::filesystem::path& base_dir, ScenarioSpec& s) {
  const Embedded e = file_or_table(t, "identify", "an identification config", base_dir, s.name);
  s.identification_text = e.text;
  s.identification_source = e.source;
  s.identification_dir = e.dir;
  try {
    const scenario::IdentificationConfig c = scenario::parse_identification_config(
        s.identification_text, s.identification_source, s.identification_dir);
    s.identification_model = c.model;
    const std::string& flight = c.model == "battery" ? c.battery.scenario_name : c.quadrotor.scenario_name;
    s.identification_inputs =
        s.identification_text + (c.model == "fixed_wing" ? "" : file_text(s.identification_dir / flight));
  } catch (const scenario::ScenarioError& e) {
    throw SuiteError(e.what());
  }
}

// Whether an estimator of the scenario's application runs in it.
bool applies(const ScenarioSpec& s, const std::string& estimator) {
  if (s.application == "tracking") return tracking_case_has(s.tracking_case, estimator);
  if (s.application == "fdi")
    return fdi_estimator_applies(scenario::parse_scenario(s.flight_text, s.flight_source).config, estimator);
  if (s.application == "control")
    return control_row_applies(scenario::parse_scenario(s.flight_text, s.flight_source).config, estimator);
  if (s.application != "identification") return true;
  const std::vector<std::string>& methods = scenario::identification_methods(s.identification_model);
  return std::find(methods.begin(), methods.end(), identification_method(estimator)) != methods.end();
}

ScenarioSpec scenario_spec(Table t, const std::filesystem::path& base_dir) {
  ScenarioSpec s;
  std::vector<std::string> app_names;
  for (const ApplicationInfo& a : applications()) app_names.push_back(a.name);
  const toml::node* name = t.get("name");
  if (!name || !name->is_string()) t.fail(name, "name", "expected the scenario's name (a string)");
  s.name = *name->value<std::string>();
  const toml::node* app = t.get("application");
  if (!app) t.fail(nullptr, "application", fmt::format("missing (one of: {})", fmt::join(app_names, ", ")));
  if (!app->is_string() ||
      std::find(app_names.begin(), app_names.end(), *app->value<std::string>()) == app_names.end())
    t.fail(app, "application", fmt::format("expected one of: {}", fmt::join(app_names, ", ")));
  s.application = *app->value<std::string>();
  const toml::node* condition = t.get("condition");
  if (condition) {
    const auto& allowed = suite_conditions();
    if (!condition->is_string() ||
        std::find(allowed.begin(), allowed.end(), *condition->value<std::string>()) == allowed.end())
      t.fail(condition, "condition", fmt::format("expected one of: {}", fmt::join(allowed, ", ")));
    s.condition = *condition->value<std::string>();
  }
  const ApplicationInfo& info = application(s.application);
  if (s.application == "tracking") {
    const toml::node* c = t.get("case");
    const auto& cases = tracking_case_names();
    if (!c || !c->is_string() ||
        std::find(cases.begin(), cases.end(), *c->value<std::string>()) == cases.end())
      t.fail(c, "case", fmt::format("expected one of: {}", fmt::join(cases, ", ")));
    s.tracking_case = *c->value<std::string>();
  } else if (s.application == "identification") {
    identification_of(t, base_dir, s);
  } else {
    const Embedded e = file_or_table(t, "flight", "a scenario file", base_dir, s.name);
    s.flight_text = e.text;
    s.flight_source = e.source;
    if (t.get("duration_s")) s.duration_s = t.positive("duration_s", 1.0);
    // A bad flight, or one the simulator would refuse (too long, a log beyond its memory
    // limit), fails the suite now, not mid-campaign.
    try {
      sim::SimulationConfig flight = scenario::parse_scenario(s.flight_text, s.flight_source).config;
      if (s.duration_s) flight.duration_s = *s.duration_s;
      sim::check_flyable(flight);
    } catch (const scenario::ScenarioError& e) {
      throw SuiteError(e.what());
    } catch (const std::invalid_argument& e) {
      t.fail(t.get("flight"), "flight", e.what());
    }
  }
  std::vector<std::string> names;
  for (const EstimatorInfo& e : info.estimators)
    if (applies(s, e.name)) names.push_back(e.name);
  s.estimators = t.strings("estimators", names);
  for (std::size_t i = 0; i < s.estimators.size(); ++i)
    if (std::find(s.estimators.begin(), s.estimators.begin() + i, s.estimators[i]) !=
        s.estimators.begin() + i)
      t.fail(t.get("estimators"), "estimators", "'" + s.estimators[i] + "' is named twice");
  if (s.estimators.empty()) s.estimators = names;
  t.finish();
  return s;
}

}  // namespace

std::string ScenarioSpec::fingerprint() const {
  // The flight's content, not its file name: an edited scenario is a different one.
  return fmt::format("{}|{}|{}|{}|{}|{}|{}", application, condition, tracking_case,
                     std::hash<std::string>{}(flight_text), std::hash<std::string>{}(identification_inputs),
                     duration_s ? *duration_s : -1.0, name);
}

std::string slug(const std::string& name) {
  std::string out;
  for (const char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (!out.empty() && out.back() != '-') {
      out += '-';
    }
  }
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out.empty() ? "unnamed" : out;
}

Suite parse_suite(const std::string& text, const std::string& source, const std::filesystem::path& base_dir) {
  const toml::table root = scenario::parse_toml<SuiteError>(text, source);
  Table t(root, "", source);
  Suite suite;
  const toml::node* name = t.get("name");
  if (name && !name->is_string()) t.fail(name, "name", "expected a string");
  suite.name = name ? *name->value<std::string>() : std::filesystem::path(source).stem().string();
  suite.seeds = static_cast<int>(t.integer("seeds", suite.seeds, 1, 10000));
  scenario::each_table(
      t, "scenario", [&](Table s) { suite.scenarios.push_back(scenario_spec(std::move(s), base_dir)); },
      source);
  if (suite.scenarios.empty()) t.fail(nullptr, "scenario", "the suite has no [[scenario]]");
  std::set<std::string> slugs;
  for (const ScenarioSpec& s : suite.scenarios)
    if (!slugs.insert(slug(s.name)).second)
      throw SuiteError(fmt::format("{}: scenario '{}': two scenarios share this name", source, s.name));
  t.finish();
  return suite;
}

Suite load_suite(const std::filesystem::path& file) {
  std::string text;
  try {
    text = file_text(file);
  } catch (const io::FormatError& e) {
    throw SuiteError(e.what());
  }
  return parse_suite(text, file.string(), file.parent_path());
}

}  // namespace uavkf::app
