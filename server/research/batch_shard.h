#pragma once
// One shard of a batch (`wmrlab batch SPEC --shard i/N --db FILE`, docs/scale-out.md): the
// members whose index = i (mod N) of the batch's deterministic member list (batch_plan.h), run
// into their own store file, which server/storage/store_merge.h merges back. Resumable: a rerun
// on the same file skips the members stored whole and runs again those left half-way (a run the
// store found running or queued when it opened is marked interrupted; a stopped run counts as
// half-way too), after deleting their partial runs.
//
// Tunings are not sharded: NLopt's algorithms (tuning_manager.h) choose each trial from the
// objectives of the previous ones, so their trials are sequential by nature; a random or Latin
// hypercube exploration is a batch (mode random / lhs) and shards like any other.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "server/live/run_manager.h"
#include "server/research/batch_plan.h"
#include "server/scenarios/scenario_source.h"
#include "server/storage/research_store.h"

namespace wmrlab {

inline constexpr std::int64_t kMaxShards = 10000;

struct ShardSelection {
  std::int64_t index = 0;
  std::int64_t count = 1;
  bool Holds(std::size_t member) const { return static_cast<std::int64_t>(member) % count == index; }
};

// "i/N" with 0 <= i < N <= kMaxShards; std::invalid_argument naming the rule otherwise.
ShardSelection ParseShardSelection(std::string_view text);

// A batch document checked as BatchManager::Start checks it (its members apart): parsed, its base
// resolved, every pointer found in the base. ValidationError with every problem otherwise.
struct CheckedBatch {
  BatchSpec spec;
  ResolvedBase base;
};
CheckedBatch CheckBatchDocument(const nlohmann::json& document, const PresetLoader& presets);

struct ShardProgress {
  std::size_t total = 0;    // members of this shard
  std::size_t skipped = 0;  // stored whole by an earlier run of the shard
  std::size_t ended = 0;    // run now and ended (any status)
  std::size_t not_finished = 0;  // of those, ended otherwise than finished
  std::size_t running = 0;
};

struct ShardOutcome {
  std::int64_t batch_id = 0;  // in the shard file
  ShardProgress progress;
  bool cancelled = false;
};

// Runs the shard of `document` into `research`'s store, at most runs.workers() members at once.
// Throws ValidationError for a bad document or member (nothing stored then), StoreError when
// the file holds another shard (another batch, i/N or code version). `progress` is called after
// every member's end; setting `cancel` stops the members in flight and starts no more.
ShardOutcome RunBatchShard(const nlohmann::json& document, const ShardSelection& shard, ResearchStore& research,
                           RunManager& runs, const PresetLoader& presets,
                           const std::function<void(const ShardProgress&)>& progress, const std::atomic<bool>& cancel);

}  // namespace wmrlab
