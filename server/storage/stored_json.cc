#include "server/storage/stored_json.h"

#include "server/common/json_output.h"

namespace wmrlab {

std::string DumpForStorage(const nlohmann::json& value) { return DumpJson(value); }

nlohmann::json ParseStored(const std::optional<std::string>& text) {
  if (!text || text->empty()) return nullptr;
  return nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
}

}  // namespace wmrlab
