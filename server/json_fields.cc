#include "server/json_fields.h"

namespace wmrlab {

void RequireKnownFields(const nlohmann::json& object, const std::string& at, std::initializer_list<const char*> known,
                        ValidationIssues& issues) {
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    std::string names;
    for (const char* name : known) {
      found = found || key == name;
      names += (names.empty() ? "" : ", ") + std::string(name);
    }
    if (!found) issues.Add(at + "/" + PointerToken(key), "is not a known field (known: " + names + ")", &value);
  }
}

bool IsNonNegativeInteger(const nlohmann::json& value) {
  return value.is_number_unsigned() || (value.is_number_integer() && value.get<std::int64_t>() >= 0);
}

}  // namespace wmrlab
