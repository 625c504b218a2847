// Sample files written by `wmrlab run --samples` (server/cli/sample_files.h) and the JSON output
// guard (server/common/json_output.h): exact file contents for small hand-made runs.

#include "server/cli/sample_files.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/common/json_output.h"
#include "server/scenarios/json_file.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

class TempDir {
 public:
  TempDir() {
    path_ = std::filesystem::temp_directory_path() /
            ("wmrlab_sample_files_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Feeds a layout and rows through `sink` as the simulation loop would.
void Feed(SampleSink& sink, const std::vector<std::string>& names, const std::vector<std::vector<double>>& rows) {
  sink.OnStart(ChannelLayout{names});
  std::uint64_t seq = 0;
  for (const auto& row : rows) {
    Sample sample;
    sample.seq = seq++;
    sample.t = row.empty() ? 0.0 : row[0];
    sample.values = row;
    sink.OnSample(sample);
  }
  sink.OnFinish(RunOutcome{});
}

const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

TEST(SampleFiles, CsvHasAHeaderAndShortestRoundTripNumbers) {
  TempDir dir;
  const auto path = dir / "run.csv";
  auto writer = MakeSampleFileWriter(path);
  Feed(*writer, {"t", "x", "u0"}, {{0, 0.1, -2}, {0.001, 1.0 / 3.0, 1e-300}, {0.002, kNan, -kInf}});
  EXPECT_EQ(writer->error(), "");
  EXPECT_EQ(ReadText(path),
            "t,x,u0\n"
            "0,0.1,-2\n"
            "0.001,0.3333333333333333,1e-300\n"
            "0.002,nan,-inf\n");
}

TEST(SampleFiles, CsvNumbersReadBackExactly) {
  TempDir dir;
  const auto path = dir / "exact.csv";
  const std::vector<double> values = {M_PI, -std::exp(1.0) * 1e-17, 123456789.123456789, 5e-324, 1.7976931348623157e308};
  auto writer = MakeSampleFileWriter(path);
  std::vector<std::vector<double>> rows;
  for (double v : values) rows.push_back({0.0, v});
  Feed(*writer, {"t", "v"}, rows);
  std::istringstream lines(ReadText(path));
  std::string line;
  std::getline(lines, line);
  for (double expected : values) {
    ASSERT_TRUE(std::getline(lines, line));
    // strtod, not stod: stod refuses subnormals such as 5e-324.
    EXPECT_EQ(std::strtod(line.c_str() + line.find(',') + 1, nullptr), expected) << line;
  }
}

TEST(SampleFiles, CsvQuotesOddChannelNamesAndAddsTimeWhenMissing) {
  TempDir dir;
  const auto path = dir / "names.csv";
  auto writer = MakeSampleFileWriter(path);
  Sample sample;
  const std::vector<double> row = {4, 5};
  sample.t = 0.5;
  sample.values = row;
  writer->OnStart(ChannelLayout{{"a,b", "say \"hi\""}});
  writer->OnSample(sample);
  writer->OnFinish(RunOutcome{});
  EXPECT_EQ(ReadText(path), "t,\"a,b\",\"say \"\"hi\"\"\"\n0.5,4,5\n");
}

TEST(SampleFiles, JsonIsColumnarWithStringsForNonFinite) {
  TempDir dir;
  const auto path = dir / "run.JSON";  // the extension is matched case-insensitively
  auto writer = MakeSampleFileWriter(path);
  Feed(*writer, {"t", "x", "theta"}, {{0, 1.5, kNan}, {0.01, 2.5, kInf}, {0.02, 3.5, 0.25}});
  EXPECT_EQ(writer->error(), "");
  const json document = json::parse(ReadText(path));
  EXPECT_EQ(document["channels"], json({"t", "x", "theta"}));
  EXPECT_EQ(document["data"]["t"], json({0, 0.01, 0.02}));
  EXPECT_EQ(document["data"]["x"], json({1.5, 2.5, 3.5}));
  EXPECT_EQ(document["data"]["theta"], json({"NaN", "Infinity", 0.25}));  // never null
  EXPECT_EQ(document.size(), 2u);
}

TEST(SampleFiles, JsonOfARunWithoutSamplesIsStillValid) {
  TempDir dir;
  const auto path = dir / "empty.json";
  auto writer = MakeSampleFileWriter(path);
  Feed(*writer, {"t", "x"}, {});
  const json document = json::parse(ReadText(path));
  EXPECT_EQ(document["data"]["x"], json::array());
}

TEST(SampleFiles, RefusesUnknownExtensionsAndUnwritablePaths) {
  TempDir dir;
  try {
    MakeSampleFileWriter(dir / "run.txt");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("run.txt: the samples file must end in .csv or .json"));
  }
  try {
    MakeSampleFileWriter(dir / "no" / "such" / "dir.csv");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("dir.csv: cannot write: No such file or directory"));
  }
}

TEST(SampleFiles, ReportsAWriteFailure) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  CsvSampleWriter writer("/dev/full");
  std::vector<std::vector<double>> rows(20000, {1.0, 2.0, 3.0});
  Feed(writer, {"t", "a", "b"}, rows);
  EXPECT_THAT(writer.error(), HasSubstr("/dev/full: write failed"));
}

TEST(JsonOutput, NonFiniteNumbersBecomeStringsAndBadUtf8IsReplaced) {
  const json value = {{"a", kNan}, {"b", {1.0, -kInf, 2}}, {"c", "ok \xFF"}, {"d", {{"e", kInf}}}};
  const std::string text = DumpJson(value);
  EXPECT_EQ(text,
            "{\"a\":\"NaN\",\"b\":[1.0,\"-Infinity\",2],\"c\":\"ok \xEF\xBF\xBD\",\"d\":{\"e\":\"Infinity\"}}");
  EXPECT_EQ(StoredNumber(json("-Infinity")), -kInf);
  EXPECT_TRUE(std::isnan(*StoredNumber(json("NaN"))));
  EXPECT_EQ(StoredNumber(json(2.5)), 2.5);
  EXPECT_EQ(StoredNumber(json("nan")), std::nullopt);
  EXPECT_EQ(StoredNumber(json(nullptr)), std::nullopt);
  json parsed;
  EXPECT_NO_THROW(parsed = json::parse(text));
}

TEST(JsonFile, ReportsLineAndColumnOfASyntaxError) {
  TempDir dir;
  const auto path = dir / "broken.json";
  std::ofstream(path) << "{\n  \"duration\": 10,\n  \"dt\": 0.001,,\n}\n";
  try {
    ReadJsonFile(path);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("broken.json: not valid JSON: parse error at line 3, column 15"));
    EXPECT_THAT(error.what(), ::testing::Not(HasSubstr("[json.exception")));
  }
}

TEST(JsonFile, ReportsAMissingFileAndADirectory) {
  TempDir dir;
  try {
    ReadJsonFile(dir / "absent.json");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("absent.json: cannot open: No such file or directory"));
  }
  try {
    ReadJsonFile(dir / ".");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("is a directory"));
  }
}

}  // namespace
}  // namespace wmrlab
