#include "server/scenarios/presets.h"

#include <algorithm>
#include <system_error>

#include "server/scenarios/json_file.h"

namespace wmrlab {

bool IsValidPresetName(const std::string& name) {
  if (name.empty() || name.size() > 100 || name.front() == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' ||
           c == '.';
  });
}

std::vector<std::string> PresetLibrary::Names() const {
  std::vector<std::string> names;
  std::error_code code;
  for (std::filesystem::directory_iterator it(directory_, code), end; !code && it != end; it.increment(code)) {
    const auto& path = it->path();
    std::error_code file_code;
    if (path.extension() != ".json" || !it->is_regular_file(file_code)) continue;
    std::string stem = path.stem().string();
    if (IsValidPresetName(stem)) names.push_back(std::move(stem));
  }
  std::sort(names.begin(), names.end());
  return names;
}

bool PresetLibrary::Contains(const std::string& name) const {
  std::error_code code;
  return IsValidPresetName(name) && std::filesystem::is_regular_file(PathOf(name), code);
}

nlohmann::json PresetLibrary::Load(const std::string& name) const {
  if (!Contains(name)) {
    std::string known;
    for (const auto& n : Names()) known += (known.empty() ? "" : ", ") + n;
    if (known.empty()) known = "none in " + directory_.string();
    throw InputError("unknown preset '" + name + "' (known: " + known + ")");
  }
  return ReadJsonFile(PathOf(name));
}

}  // namespace wmrlab
