#pragma once
// Presets: scenario files <directory>/<name>.json a user starts by name ("wmrlab run
// rmpc-kinematic", the dashboard's one-click list). The directory is passed in; where it is
// found (environment, install layout, source tree) is the program's business
// (server/scenarios/preset_directory.h).

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace wmrlab {

// A preset name is a file stem of letters, digits, '-', '_' and '.', not starting with '.':
// names come from users (URLs, the command line), so they must never reach outside the
// directory.
bool IsValidPresetName(const std::string& name);

class PresetLibrary {
 public:
  explicit PresetLibrary(std::filesystem::path directory) : directory_(std::move(directory)) {}

  const std::filesystem::path& directory() const { return directory_; }

  // Names of the presets present, sorted; empty when the directory does not exist.
  std::vector<std::string> Names() const;
  bool Contains(const std::string& name) const;
  std::filesystem::path PathOf(const std::string& name) const { return directory_ / (name + ".json"); }

  // The preset's JSON as written (parse it with ParseScenario). Throws InputError for a bad or
  // unknown name (listing the known ones) and for a file that is not valid JSON.
  nlohmann::json Load(const std::string& name) const;

 private:
  std::filesystem::path directory_;
};

}  // namespace wmrlab
