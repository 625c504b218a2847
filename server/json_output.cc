#include "server/json_output.h"

#include <cmath>

namespace wmrlab {

nlohmann::json NonFiniteAsNull(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::number_float:
      return std::isfinite(value.get<double>()) ? value : nlohmann::json(nullptr);
    case nlohmann::json::value_t::object: {
      nlohmann::json out = nlohmann::json::object();
      for (const auto& [key, item] : value.items()) out[key] = NonFiniteAsNull(item);
      return out;
    }
    case nlohmann::json::value_t::array: {
      nlohmann::json out = nlohmann::json::array();
      for (const auto& item : value) out.push_back(NonFiniteAsNull(item));
      return out;
    }
    default:
      return value;
  }
}

std::string DumpJson(const nlohmann::json& value, int indent) {
  return NonFiniteAsNull(value).dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace wmrlab
