#include "server/common/json_fields.h"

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

bool CheckName(const nlohmann::json& value, const std::string& at, std::size_t max_length, ValidationIssues& issues) {
  if (!value.is_string() || value.get_ref<const std::string&>().empty() ||
      value.get_ref<const std::string&>().size() > max_length) {
    issues.Add(at, "must be a string of 1 to " + std::to_string(max_length) + " characters", &value);
    return false;
  }
  for (const char c : value.get_ref<const std::string&>()) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) {
      issues.Add(at, "must not contain control characters (CR, LF, tab and the like)", &value);
      return false;
    }
  }
  return true;
}

bool IsNonNegativeInteger(const nlohmann::json& value) {
  return value.is_number_unsigned() || (value.is_number_integer() && value.get<std::int64_t>() >= 0);
}

}  // namespace wmrlab
