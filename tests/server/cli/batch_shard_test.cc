// `wmrlab batch --shard i/N` and `wmrlab merge` (docs/scale-out.md): a batch run as shards and
// merged equals the batch run locally bit for bit, in member order; merging twice changes
// nothing; a shard resumes; shards of another batch or code version are refused.


#include <fstream>
#include <sstream>
#include <tuple>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/cli/batch_command.h"
#include "server/cli/merge_command.h"
#include "server/storage/research_store.h"
#include "server/storage/sqlite_handle.h"
#include "server/storage/store.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

struct Output {
  int code = 0;
  std::string out, err;
};

Output Batch(const std::vector<std::string>& args) {
  std::ostringstream o, e;
  const int code = BatchCommand(args, o, e);
  return {code, o.str(), e.str()};
}

Output Merge(const std::vector<std::string>& args) {
  std::ostringstream o, e;
  const int code = MergeCommand(args, o, e);
  return {code, o.str(), e.str()};
}

// 3 x 2 gains over 2 seeds: 12 members, with sensor noise so that the seeds matter.
std::string WriteSweep(const testing::ScratchDirectory& dir, const std::string& name = "sweep") {
  const std::string file = (dir / (name + ".json")).string();
  std::ofstream(file) << json{{"name", name},
                              {"base", {{"preset", "kanayama-circle"},
                                        {"overrides", {{"/duration", 0.5}, {"/record/rate", 50},
                                                       {"/sensor_noise/position_std", 0.01}}}}},
                              {"mode", "grid"},
                              {"parameters", {{{"pointer", "/controller/params/k1"}, {"values", {0.5, 1.0, 2.0}}},
                                              {{"pointer", "/controller/params/k2"}, {"values", {2.0, 4.0}}}}},
                              {"seeds", {1, 2}}}
                              .dump();
  return file;
}

// Member index, run status, scenario, metrics text, events, every sample chunk: the newest batch.
using MemberRow = std::tuple<std::int64_t, std::string, std::string, std::string, std::int64_t, std::string>;
std::vector<MemberRow> Members(const std::string& path) {
  Database db(path, false);
  Statement select(db, R"sql(
    SELECT m.member_index, r.status, r.scenario, COALESCE(me.data, ''),
           (SELECT count(*) FROM events e WHERE e.run_id = r.id),
           COALESCE((SELECT group_concat(hex(data), '') FROM
                      (SELECT data FROM samples s WHERE s.run_id = r.id ORDER BY channel, chunk)), '')
    FROM batch_members m JOIN runs r ON r.id = m.run_id LEFT JOIN metrics me ON me.run_id = r.id
    WHERE m.batch_id = (SELECT max(id) FROM batches) ORDER BY m.member_index)sql");
  std::vector<MemberRow> rows;
  while (select.Step())
    rows.emplace_back(select.Integer(0), select.Text(1), select.Text(2), select.Text(3), select.Integer(4), select.Text(5));
  return rows;
}

std::int64_t Count(const std::string& path, const std::string& sql) {
  Database db(path, false);
  return db.QueryInteger(sql);
}

TEST(BatchShardTest, ShardsMergedEqualTheLocalBatchBitForBitAndAMergeTwiceChangesNothing) {
  testing::ScratchDirectory dir;
  const std::string spec = WriteSweep(dir);
  const std::string local = (dir / "local.db").string(), merged = (dir / "merged.db").string();
  ASSERT_EQ(Batch({spec, "--db", local, "--workers", "2", "--quiet"}).code, 0);
  std::vector<std::string> merge_args = {"--into", merged};
  for (int shard = 0; shard < 3; ++shard) {
    const std::string file = (dir / ("shard-" + std::to_string(shard) + ".db")).string();
    const Output run = Batch({spec, "--shard", std::to_string(shard) + "/3", "--db", file, "--workers", "1", "--quiet"});
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_EQ(json::parse(run.out)["members"], 4);  // 12 members, index = shard (mod 3)
    merge_args.push_back(file);
  }
  // Merged out of order: member order comes from the indices, not from the merge order.
  std::swap(merge_args[2], merge_args[4]);
  const Output first = Merge(merge_args);
  ASSERT_EQ(first.code, 0) << first.err;
  EXPECT_EQ(json::parse(first.out)["runs_copied"], 12);
  EXPECT_EQ(json::parse(first.out)["batches"][0]["status"], "finished");
  const auto expected = Members(local);
  ASSERT_EQ(expected.size(), 12u);
  EXPECT_EQ(Members(merged), expected);

  const std::int64_t runs = Count(merged, "SELECT count(*) FROM runs");
  const std::int64_t chunks = Count(merged, "SELECT count(*) FROM samples");
  const Output again = Merge(merge_args);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(json::parse(again.out)["runs_copied"], 0);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM runs"), runs);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM samples"), chunks);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM batches"), 1);
  EXPECT_EQ(Members(merged), expected);
}

TEST(BatchShardTest, AShardResumesRunningOnlyTheMembersNotStoredWhole) {
  testing::ScratchDirectory dir;
  const std::string spec = WriteSweep(dir);
  const std::string file = (dir / "shard.db").string();
  ASSERT_EQ(Batch({spec, "--shard", "1/2", "--db", file, "--quiet"}).code, 0);
  {
    // As a killed shard leaves it: one member interrupted half-way, its samples cut.
    Database db(file, false);
    db.Execute("UPDATE runs SET status = 'running' WHERE id = (SELECT max(id) FROM runs)");
    db.Execute("DELETE FROM metrics WHERE run_id = (SELECT max(id) FROM runs)");
  }
  const Output rerun = Batch({spec, "--shard", "1/2", "--db", file, "--quiet"});
  ASSERT_EQ(rerun.code, 0) << rerun.err;
  const json outcome = json::parse(rerun.out);
  EXPECT_EQ(outcome["members"], 6);
  EXPECT_EQ(outcome["skipped"], 5);
  EXPECT_EQ(outcome["ran"], 1);
  EXPECT_EQ(Count(file, "SELECT count(*) FROM runs"), 6);  // the partial run went
  EXPECT_EQ(Count(file, "SELECT count(*) FROM runs WHERE status = 'finished'"), 6);

  // The same file for another shard or another batch is refused.
  EXPECT_EQ(Batch({spec, "--shard", "0/2", "--db", file, "--quiet"}).code, 1);
  const Output other = Batch({WriteSweep(dir, "other"), "--shard", "1/2", "--db", file, "--quiet"});
  EXPECT_EQ(other.code, 1);
  EXPECT_NE(other.err.find("another batch"), std::string::npos) << other.err;
}

TEST(BatchShardTest, MergeRefusesAnotherBatchAnotherCodeVersionAndACorruptFileUnlessForced) {
  testing::ScratchDirectory dir;
  const std::string spec = WriteSweep(dir), other_spec = WriteSweep(dir, "other");
  const std::string a = (dir / "a.db").string(), b = (dir / "b.db").string(), other = (dir / "other.db").string();
  ASSERT_EQ(Batch({spec, "--shard", "0/2", "--db", a, "--quiet"}).code, 0);
  ASSERT_EQ(Batch({spec, "--shard", "1/2", "--db", b, "--quiet"}).code, 0);
  ASSERT_EQ(Batch({other_spec, "--shard", "0/2", "--db", other, "--quiet"}).code, 0);
  const std::string merged = (dir / "merged.db").string();

  const Output mixed = Merge({"--into", merged, a, other});
  EXPECT_EQ(mixed.code, 1);
  EXPECT_NE(mixed.err.find("another batch"), std::string::npos) << mixed.err;
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM runs"), 6);  // a merged, other not

  {
    Database db(b, false);
    db.Execute("UPDATE wmrlab_shard SET code_version = 'elsewhere'");
  }
  const Output version = Merge({"--into", merged, b});
  EXPECT_EQ(version.code, 1);
  EXPECT_NE(version.err.find("code version elsewhere"), std::string::npos) << version.err;
  EXPECT_EQ(Merge({"--into", merged, "--force", b}).code, 0);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM batches WHERE status = 'finished'"), 1);

  const std::string corrupt = (dir / "corrupt.db").string();
  std::ofstream(corrupt) << std::string(8192, 'x');
  EXPECT_EQ(Merge({"--into", merged, corrupt}).code, 1);
  const std::string plain = (dir / "plain.db").string();
  { Store store(plain); }
  const Output not_shard = Merge({"--into", merged, plain});
  EXPECT_EQ(not_shard.code, 1);
  EXPECT_NE(not_shard.err.find("is no shard"), std::string::npos) << not_shard.err;
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM runs"), 12);
}

TEST(BatchShardTest, BadShardOptionsAreExitTwoNamingTheRule) {
  testing::ScratchDirectory dir;
  const std::string spec = WriteSweep(dir);
  const std::string file = (dir / "s.db").string();
  for (const auto& [shard, rule] : std::vector<std::pair<std::string, std::string>>{
           {"3/3", "from 0 to N-1"}, {"0/0", "from 1 to"}, {"a/2", "whole numbers"}, {"1", "i/N"}}) {
    const Output run = Batch({spec, "--shard", shard, "--db", file});
    EXPECT_EQ(run.code, 2) << shard;
    EXPECT_NE(run.err.find(rule), std::string::npos) << shard << ": " << run.err;
  }
  EXPECT_NE(Batch({spec, "--shard", "0/2"}).err.find("--shard needs --db"), std::string::npos);
  EXPECT_NE(Batch({spec, "--executor", "kubernetes"}).err.find("--executor must be slurm"), std::string::npos);
  EXPECT_EQ(Batch({spec, "--executor", "slurm", "--shards", "5000"}).code, 2);
  EXPECT_EQ(Merge({"--into", (dir / "m.db").string()}).code, 2);
}

}  // namespace
}  // namespace wmrlab
