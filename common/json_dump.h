// JSON text for what the programs print and write (stats lines, load reports, sidecars, JSON
// log lines), from nlohmann::json.
#pragma once

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

namespace voxel {

// `value` as JSON text; indent < 0 gives one line. Strings holding invalid UTF-8 (file names and
// client labels may be any bytes) have those bytes replaced by U+FFFD instead of throwing.
// Json: nlohmann::json, or nlohmann::ordered_json where the order of keys helps a reader.
template <typename Json>
std::string DumpJson(const Json& value, int indent = -1) {
  return value.dump(indent, ' ', false, Json::error_handler_t::replace);
}

// A measurement rounded to thousandths, so timings and rates stay readable in the output.
inline double Thousandths(double v) { return std::round(v * 1000.0) / 1000.0; }

}  // namespace voxel
