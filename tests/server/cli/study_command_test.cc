// `wmrlab study`: --list, a fixture study run reduced into a scratch store with its report
// files, exit 3 when a verdict differs from the expected one, exit 2 with the file's pointers.

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/cli/study_command.h"
#include "server/scenarios/json_file.h"
#include "tests/server/scratch_directory.h"
#include "wmrlab_source_dir.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

const std::string kFixtures = std::string(WMRLAB_SOURCE_DIR) + "/tests/server/research/studies";

int RunStudy(const std::vector<std::string>& args, std::string& out, std::string& err) {
  std::ostringstream o, e;
  const int code = StudyCommand(args, o, e);
  out = o.str();
  err = e.str();
  return code;
}

TEST(StudyCommandTest, ListsTheStudiesWithPaperWhereTitleAndExpectedVerdict) {
  std::string out, err;
  ASSERT_EQ(RunStudy({"--list", "--studies-dir", kFixtures}, out, err), 0) << err;
  EXPECT_NE(out.find("fixture-threshold\tpaper 000\tpresets/kanayama-circle.json (description)\t"), std::string::npos) << out;
  EXPECT_NE(out.find("expected reproduced"), std::string::npos) << out;
  EXPECT_NE(out.find("fixture-paired\t"), std::string::npos) << out;
}

TEST(StudyCommandTest, RunsAStudyReducedAndWritesItsReport) {
  testing::ScratchDirectory dir;
  const std::string report_dir = (dir / "report").string();
  std::string out, err;
  const int code = RunStudy({"fixture-threshold", "--reduced", "--studies-dir", kFixtures, "--db", (dir / "s.db").string(),
                             "--workers", "2", "--out", report_dir, "--quiet"}, out, err);
  ASSERT_EQ(code, 0) << out << err;
  EXPECT_NE(out.find("fixture-threshold: not reproduced (expected not reproduced)"), std::string::npos) << out;
  for (const char* file : {"report.md", "report.tex", "report.json", "final_error.svg"})
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(report_dir) / file)) << file;
  const json report = ReadJsonFile(std::filesystem::path(report_dir) / "report.json");
  EXPECT_EQ(report["verdict"], "not_reproduced");
  EXPECT_EQ(report["reduced"], true);
  EXPECT_EQ(report["groups"][0]["runs"], 1);
  EXPECT_EQ(report["groups"][0]["members"][0]["status"], "finished");
  EXPECT_TRUE(report["paper_values"][0]["ours_value"].is_number());
  EXPECT_EQ(report["batch_ids"].size(), 1u);
  // Read through a stringstream: GCC 12 at -O3 warns of a null dereference (a false positive)
  // when an istreambuf_iterator range builds the string directly.
  std::ifstream svg(std::filesystem::path(report_dir) / "final_error.svg");
  std::ostringstream contents;
  contents << svg.rdbuf();
  const std::string text = contents.str();
  EXPECT_NE(text.find("final_error [m]"), std::string::npos);  // the axis title with its unit
}

TEST(StudyCommandTest, AVerdictThatDiffersExitsThree) {
  testing::ScratchDirectory dir;
  json study = ReadJsonFile(kFixtures + "/fixture-threshold.json");
  study["name"] = "changed";
  study["expected_verdict_reduced"] = "reproduced";
  const std::string file = (dir / "changed.json").string();
  std::ofstream(file) << study.dump();
  std::string out, err;
  const int code = RunStudy({file, "--reduced", "--db", (dir / "s.db").string(), "--out", (dir / "r").string(), "--quiet"}, out, err);
  EXPECT_EQ(code, kExitVerdictDiffers) << out << err;
  EXPECT_NE(out.find("DIFFERS"), std::string::npos) << out;
}

TEST(StudyCommandTest, BadInputExitsTwoNamingThePointers) {
  testing::ScratchDirectory dir;
  json study = ReadJsonFile(kFixtures + "/fixture-threshold.json");
  study["name"] = "broken";
  study["runs"][0]["seeds"] = {{"first", 1}, {"count", 0}};
  study["verdict"]["group"] = "nobody";
  const std::string file = (dir / "broken.json").string();
  std::ofstream(file) << study.dump();
  std::string out, err;
  EXPECT_EQ(RunStudy({file, "--db", (dir / "s.db").string()}, out, err), 2);
  EXPECT_NE(err.find("/runs/0/seeds/count"), std::string::npos) << err;
  EXPECT_NE(err.find("/verdict/group"), std::string::npos) << err;
  EXPECT_EQ(RunStudy({"no-such-study", "--studies-dir", kFixtures}, out, err), 2);
  EXPECT_NE(err.find("no study no-such-study"), std::string::npos) << err;
  EXPECT_EQ(RunStudy({"fixture-threshold", "--executor", "k8s"}, out, err), 2);
  // A pointer that leads nowhere in the preset: refused when the batch starts, named in the file.
  study = ReadJsonFile(kFixtures + "/fixture-threshold.json");
  study["name"] = "typo";
  study["runs"][0]["parameters"] = {{{"pointer", "/controller/params/k9"}, {"values", {1, 2}}}};
  const std::string typo = (dir / "typo.json").string();
  std::ofstream(typo) << study.dump();
  EXPECT_EQ(RunStudy({typo, "--db", (dir / "s.db").string(), "--quiet"}, out, err), 2);
  EXPECT_NE(err.find("/runs/0/parameters/0/pointer"), std::string::npos) << err;
}

}  // namespace
}  // namespace wmrlab
