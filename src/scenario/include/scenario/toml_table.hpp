#pragma once
// Strict reading of TOML tables (toml++) for the scenario and suite files: typed getters with
// ranges, unknown keys reported, every error naming the file, line and key.
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "uavkf/core/types.hpp"

namespace uavkf::scenario {

/// A table being read: remembers the keys taken, so leftovers are reported as unknown.
/// Every error is an `Error` with the message "SOURCE:LINE: key: reason".
/// TOML text parsed, a syntax error thrown as Error "SOURCE:LINE: reason".
template <class Error>
toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw Error(source + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
  }
}

template <class Error>
class TomlTable {
 public:
  TomlTable(const toml::table& t, std::string path, const std::string& source)
      : t_(t), path_(std::move(path)), source_(source) {}

  /// The key as the message shows it: at most 80 characters of a key (a hostile file's key
  /// can be megabytes long), with its length when cut.
  [[noreturn]] void fail(const toml::node* node, const std::string& key, const std::string& why) const {
    const auto line = node ? node->source().begin.line : t_.source().begin.line;
    std::string shown = qualified(key);
    if (shown.size() > 80)
      shown = shown.substr(0, 80) + "... (" + std::to_string(shown.size()) + " characters)";
    throw Error(source_ + ":" + std::to_string(line) + ": " + shown + ": " + why);
  }
  std::string qualified(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const toml::node* get(const std::string& key) {
    taken_.insert(key);
    return t_.get(key);
  }

  double number(const std::string& key, double fallback, double min = -INFINITY, double max = INFINITY) {
    const toml::node* n = get(key);
    if (!n) return fallback;
    double v;
    if (auto d = n->value<double>(); d && (n->is_floating_point() || n->is_integer())) {
      v = *d;
    } else {
      fail(n, key, "expected a number");
    }
    if (!std::isfinite(v) || v < min || v > max) {
      std::ostringstream why;
      why << "value " << v << " is outside [" << min << ", " << max << "]";
      fail(n, key, why.str());
    }
    return v;
  }
  /// A whole number in [min, max] (4.5 cells or rotor 2.5 is a mistake, not a 4 or a 2).
  long long integer(const std::string& key, long long fallback, double min, double max) {
    const double v = number(key, static_cast<double>(fallback), min, max);
    if (v != std::floor(v)) fail(get(key), key, "expected an integer");
    return static_cast<long long>(v);
  }
  double positive(const std::string& key, double fallback) {
    const double v = number(key, fallback, 0.0);
    if (!(v > 0.0)) fail(get(key), key, "must be > 0");
    return v;
  }
  bool boolean(const std::string& key, bool fallback) {
    const toml::node* n = get(key);
    if (!n) return fallback;
    if (!n->is_boolean()) fail(n, key, "expected true or false");
    return *n->value<bool>();
  }
  std::string text(const std::string& key, const std::string& fallback,
                   std::initializer_list<const char*> allowed) {
    return text(key, fallback, std::vector<std::string>(allowed.begin(), allowed.end()));
  }
  std::string text(const std::string& key, const std::string& fallback,
                   const std::vector<std::string>& allowed) {
    const toml::node* n = get(key);
    if (!n) return fallback;
    if (!n->is_string()) fail(n, key, "expected a string");
    const std::string v = *n->value<std::string>();
    std::string list;
    for (const std::string& a : allowed) {
      if (v == a) return v;
      list += (list.empty() ? "" : ", ") + a;
    }
    fail(n, key, "'" + v + "' is not one of: " + list);
  }
  Vec<3> vec3(const std::string& key, const Vec<3>& fallback) {
    const toml::node* n = get(key);
    if (!n) return fallback;
    return vec3_of(n, key);
  }
  Vec<3> vec3_of(const toml::node* n, const std::string& key) const {
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3) fail(n, key, "expected an array of 3 numbers");
    Vec<3> v;
    for (int i = 0; i < 3; ++i) {
      const auto d = (*a)[i].value<double>();
      if (!d || !std::isfinite(*d)) fail(n, key, "expected an array of 3 finite numbers");
      v(i) = *d;
    }
    return v;
  }
  /// A sub-table (missing: an empty one).
  TomlTable sub(const std::string& key) {
    const toml::node* n = get(key);
    if (!n) return TomlTable(empty_, qualified(key), source_);
    if (!n->is_table()) fail(n, key, "expected a table");
    return TomlTable(*n->as_table(), qualified(key), source_);
  }
  /// Every key not taken is an error (typos must not be silently ignored).
  void finish() const {
    for (const auto& [k, v] : t_)
      if (!taken_.count(std::string(k.str()))) fail(&v, std::string(k.str()), "unknown key");
  }
  /// An array of strings, each one of `allowed` when that is not empty.
  std::vector<std::string> strings(const std::string& key, const std::vector<std::string>& allowed = {}) {
    const toml::node* n = get(key);
    if (!n) return {};
    const toml::array* a = n->as_array();
    if (!a) fail(n, key, "expected an array of strings");
    std::vector<std::string> out;
    for (const toml::node& e : *a) {
      if (!e.is_string()) fail(&e, key, "expected an array of strings");
      const std::string v = *e.value<std::string>();
      if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
        std::string list;
        for (const std::string& x : allowed) list += (list.empty() ? "" : ", ") + x;
        fail(&e, key, "'" + v + "' is not one of: " + list);
      }
      out.push_back(v);
    }
    return out;
  }
  const std::string& source_name() const { return source_; }
  const toml::table& raw() const { return t_; }

 private:
  inline static const toml::table empty_{};
  const toml::table& t_;
  std::string path_;
  const std::string& source_;
  std::set<std::string> taken_;
};

/// Calls fn(TomlTable) for each table of the array of tables `key` ([[key]]).
template <class Error, class Fn>
void each_table(TomlTable<Error>& top, const std::string& key, Fn fn, const std::string& source) {
  const toml::node* n = top.get(key);
  if (!n) return;
  const toml::array* a = n->as_array();
  if (!a) top.fail(n, key, "expected an array of tables ([[" + key + "]])");
  int i = 0;
  for (const toml::node& e : *a) {
    if (!e.is_table()) top.fail(&e, key, "expected a table");
    fn(TomlTable<Error>(*e.as_table(), top.qualified(key) + "[" + std::to_string(i++) + "]", source));
  }
}

}  // namespace uavkf::scenario
