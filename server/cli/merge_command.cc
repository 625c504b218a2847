#include "server/cli/merge_command.h"

#include <chrono>
#include <filesystem>
#include <map>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/cli/run_command.h"
#include "server/storage/store_merge.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

constexpr const char* kUsage =
    "usage: wmrlab merge --into STORE.db SHARD.db... [--force] [--quiet]\n"
    "  --into FILE   the store to merge into (created when missing; may be a running server's)\n"
    "  SHARD.db      store files written by wmrlab batch --shard i/N\n"
    "  --force       merge shards of another code version or shard count all the same\n"
    "  --quiet       no line per shard on stderr\n"
    "Exit status: 0 every shard merged, 1 some refused or failed, 2 bad usage.\n";

constexpr std::size_t kMaxShardFiles = 10000;

}  // namespace

int MergeCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err) {
  std::string into;
  std::vector<std::string> shards;
  MergeOptions options;
  bool quiet = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      out << kUsage;
      return kExitFinished;
    } else if (arg == "--into") {
      if (i + 1 >= args.size()) {
        err << "wmrlab merge: --into needs a value\n" << kUsage;
        return kExitBadInput;
      }
      into = args[++i];
    } else if (arg == "--force") {
      options.force = true;
    } else if (arg == "--quiet") {
      quiet = true;
    } else if (!arg.empty() && arg.front() == '-') {
      err << "wmrlab merge: unknown option " << arg << "\n" << kUsage;
      return kExitBadInput;
    } else {
      shards.push_back(arg);
    }
  }
  if (into.empty() || shards.empty()) {
    err << "wmrlab merge: " << (into.empty() ? "--into STORE.db is required" : "no shard files") << "\n" << kUsage;
    return kExitBadInput;
  }
  if (shards.size() > kMaxShardFiles) {
    err << "wmrlab merge: " << shards.size() << " shard files; at most " << kMaxShardFiles << " in one call\n";
    return kExitBadInput;
  }
  const std::filesystem::path path(into);
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const auto begin = std::chrono::steady_clock::now();
  std::int64_t copied = 0, skipped = 0;
  json merged = json::array(), refused = json::array();
  std::map<std::int64_t, json> batches;
  for (const std::string& shard : shards) {
    try {
      const MergeResult result = MergeShard(into, shard, options);
      if (!options.batch_key) options.batch_key = result.shard.batch_key;
      copied += result.runs_copied;
      skipped += result.runs_skipped;
      const std::string name = std::to_string(result.shard.index) + "/" + std::to_string(result.shard.count);
      merged.push_back({{"file", shard}, {"shard", name}, {"batch_id", result.batch_id},
                        {"runs_copied", result.runs_copied}, {"runs_skipped", result.runs_skipped}});
      batches[result.batch_id] = {{"batch_id", result.batch_id}, {"status", result.batch_status},
                                  {"members_whole", result.members_whole}, {"members", result.members}};
      if (!quiet)
        err << "merged shard " << name << " (" << shard << "): " << result.runs_copied << " runs copied, "
            << result.runs_skipped << " skipped; batch " << result.batch_id << " has " << result.members_whole << " of "
            << result.members << " members\n";
    } catch (const std::exception& e) {
      refused.push_back({{"file", shard}, {"error", e.what()}});
      err << "wmrlab merge: " << e.what() << "\n";
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  json batch_list = json::array();
  for (auto& [id, batch] : batches) batch_list.push_back(std::move(batch));
  out << json{{"into", into}, {"merged", merged}, {"refused", refused}, {"batches", batch_list},
              {"runs_copied", copied}, {"runs_skipped", skipped}, {"seconds", seconds},
              {"runs_per_second", seconds > 0 ? json(static_cast<double>(copied) / seconds) : json(nullptr)}}
             .dump()
      << "\n";
  return refused.empty() ? kExitFinished : kExitRunEndedOtherwise;
}

}  // namespace wmrlab
