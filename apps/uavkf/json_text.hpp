#pragma once
// JSON text of the tool's results. Names in them come from the user's files and folders, which
// need not be UTF-8: their invalid bytes are written as U+FFFD instead of failing the dump
// (nlohmann's default throws type_error 316, after the whole run).
#include <string>

#include <nlohmann/json.hpp>

namespace uavkf::app {

template <class Json>
std::string json_text(const Json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace uavkf::app
