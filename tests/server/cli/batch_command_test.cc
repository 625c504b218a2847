// `wmrlab batch`: a batch file runs headless into a store; exit status and output; bad input.

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/cli/batch_command.h"
#include "server/storage/research_store.h"
#include "server/storage/store.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

int RunBatch(const std::vector<std::string>& args, std::string& out, std::string& err) {
  std::ostringstream o, e;
  const int code = BatchCommand(args, o, e);
  out = o.str();
  err = e.str();
  return code;
}

TEST(BatchCommandTest, RunsABatchIntoTheStoreAndPrintsItsOutcome) {
  testing::ScratchDirectory dir;
  const std::string file = (dir / "batch.json").string();
  std::ofstream(file) << json{{"base", {{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 0.5}}}}},
                              {"mode", "list"},
                              {"points", {{{"/controller/params/k1", 1.0}}, {{"/controller/params/k1", 2000.0}}}}}
                              .dump();
  std::string out, err;
  const int code = RunBatch({file, "--data-dir", (dir / "data").string(), "--workers", "2"}, out, err);
  EXPECT_EQ(code, 1) << err;  // the k1 = 2000 member diverges
  const json batch = json::parse(out);
  EXPECT_EQ(batch["status"], "finished");
  EXPECT_EQ(batch["statuses"], json({{"diverged", 1}, {"finished", 1}}));
  EXPECT_NE(err.find("100.0 %"), std::string::npos) << err;  // the progress line
  Store store((dir / "data" / "wmrlab.db").string());
  EXPECT_EQ(store.ListRuns(RunQuery{}).total, 2);
  EXPECT_EQ(ResearchStore(store).GetBatch(batch["id"])->members.size(), 2u);
}

TEST(BatchCommandTest, ListsEveryProblemOfABadBatch) {
  testing::ScratchDirectory dir;
  const std::string file = (dir / "bad.json").string();
  std::ofstream(file) << R"({"base": {"preset": "kanayama-circle"}, "mode": "lhs", "parameters": [{"pointer": "/x"}]})";
  std::string out, err;
  EXPECT_EQ(RunBatch({file, "--data-dir", (dir / "data").string()}, out, err), 2);
  EXPECT_NE(err.find("/samples"), std::string::npos) << err;
  EXPECT_NE(err.find("/parameters/0/min"), std::string::npos) << err;
  EXPECT_EQ(RunBatch({}, out, err), 2);
  EXPECT_EQ(RunBatch({file, "--bogus"}, out, err), 2);
  EXPECT_NE(err.find("--bogus"), std::string::npos);
}

}  // namespace
}  // namespace wmrlab
