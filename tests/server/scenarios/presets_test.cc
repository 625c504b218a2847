// The preset library (server/scenarios/presets.h) over a directory made for the test.

#include "server/scenarios/presets.h"

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/scenarios/json_file.h"

namespace wmrlab {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

class PresetLibraryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    directory_ = std::filesystem::temp_directory_path() /
                 ("wmrlab_presets_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(directory_);
    std::filesystem::create_directories(directory_ / "sub.json");  // a directory, not a preset
    Write("alpha.json", R"({"name": "alpha", "duration": 3})");
    Write("beta-2.json", R"({"name": "beta"})");
    Write("broken.json", "{\"name\": \"broken\"\n  \"duration\": 3}");
    Write("notes.txt", "not a preset");
    Write(".hidden.json", "{}");
    Write("with space.json", "{}");
  }
  void TearDown() override { std::filesystem::remove_all(directory_); }
  void Write(const std::string& name, const std::string& text) { std::ofstream(directory_ / name) << text; }

  std::filesystem::path directory_;
};

TEST_F(PresetLibraryTest, ListsJsonFilesWithValidNamesSorted) {
  const PresetLibrary presets(directory_);
  EXPECT_THAT(presets.Names(), ElementsAre("alpha", "beta-2", "broken"));
  EXPECT_TRUE(presets.Contains("alpha"));
  EXPECT_FALSE(presets.Contains("sub"));
  EXPECT_FALSE(presets.Contains("notes"));
}

TEST_F(PresetLibraryTest, LoadsAPresetAsWritten) {
  const PresetLibrary presets(directory_);
  EXPECT_EQ(presets.Load("alpha")["duration"], 3);
}

TEST_F(PresetLibraryTest, UnknownNameListsTheKnownOnes) {
  const PresetLibrary presets(directory_);
  try {
    presets.Load("gamma");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "unknown preset 'gamma' (known: alpha, beta-2, broken)");
  }
}

TEST_F(PresetLibraryTest, NamesCannotReachOutsideTheDirectory) {
  Write("../outside.json", "{}");
  const PresetLibrary presets(directory_);
  for (const char* name : {"../outside", "/etc/passwd", "a/b", ".hidden", "", "with space"}) {
    EXPECT_FALSE(IsValidPresetName(name)) << name;
    EXPECT_THROW(presets.Load(name), InputError) << name;
  }
  std::filesystem::remove(directory_.parent_path() / "outside.json");
}

TEST_F(PresetLibraryTest, ABrokenPresetReportsWhereItBreaks) {
  const PresetLibrary presets(directory_);
  try {
    presets.Load("broken");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("broken.json: not valid JSON: parse error at line 2, column 12"));
  }
}

TEST_F(PresetLibraryTest, AMissingDirectoryHasNoPresets) {
  const PresetLibrary presets(directory_ / "nowhere");
  EXPECT_TRUE(presets.Names().empty());
  try {
    presets.Load("alpha");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("known: none in "));
  }
}

}  // namespace
}  // namespace wmrlab
