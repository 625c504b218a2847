// Every preset shipped in presets/ must be a valid scenario for the built-in registries, and
// the preset directory the program finds must be the one in the source tree (in a build tree
// next to the sources).

#include <filesystem>

#include <gtest/gtest.h>

#include "controllers/assembly/simulation_builder.h"
#include "server/scenarios/preset_directory.h"
#include "server/scenarios/json_file.h"
#include "server/scenarios/presets.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

TEST(ShippedPresets, EveryPresetIsAValidScenario) {
  const PresetLibrary presets(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets");
  const auto names = presets.Names();
  ASSERT_FALSE(names.empty()) << "no presets in " << presets.directory();
  for (const auto& name : names) {
    SCOPED_TRACE(name);
    try {
      const Scenario scenario = ParseScenario(presets.Load(name));
      EXPECT_FALSE(scenario.description.empty()) << "a preset says what it shows";
      EXPECT_NO_THROW((void)BuildSimulation(scenario));
    } catch (const std::exception& error) {
      ADD_FAILURE() << name << ": " << error.what();
    }
  }
}

TEST(ShippedPresets, TheEnvironmentVariableWins) {
  ::setenv("WMRLAB_PRESETS_DIR", "/some/where", 1);
  EXPECT_EQ(FindPresetsDirectory(), std::filesystem::path("/some/where"));
  ::unsetenv("WMRLAB_PRESETS_DIR");
  const auto found = FindPresetsDirectory();
  EXPECT_TRUE(std::filesystem::is_directory(found)) << found;
}

}  // namespace
}  // namespace wmrlab
