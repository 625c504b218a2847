#pragma once
// Shards of one batch, each in its own store file, merged back into a store (docs/scale-out.md).
//
// A shard file is an ordinary store (the same schema, WAL) holding the batch's record with its
// whole plan, the runs of its members only, and one row in `wmrlab_shard` saying which shard of
// which batch it is. A batch is known by its key: a hash of its document as stored, so every
// shard of one document, wherever it ran, names the same batch; the store merged into keeps the
// key of each batch it assembled in `wmrlab_merged_batches`. Both tables are created here, on
// first use, beside the versioned schema (server/storage/store_schema.cc), which they do not
// change: a store that never saw a shard does not have them.
//
// Merging copies every table that refers to runs(id) (samples, metrics, events, whatever later
// schema versions add), column by column as the store declares them, so this file holds no copy
// of the schema. A member is copied when its run is stored whole in the shard (a final status
// other than stopped, interrupted or storage_full) and the merged batch has no whole run for it
// yet: merging a shard twice changes nothing, and a rerun shard fills what a failed one left.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "server/storage/store.h"

namespace wmrlab {

// The run statuses a member's run is stored whole with: one that need not be run again.
bool IsWholeRunStatus(std::string_view status);

// Hex FNV-1a 64 of the batch document as stored (batches.spec).
std::string BatchKey(std::string_view stored_spec);

struct ShardIdentity {
  std::string batch_key;
  std::int64_t batch_id = 0;  // the batch's row inside the shard file
  std::int64_t index = 0;     // this shard: members whose index = index (mod count)
  std::int64_t count = 1;
  std::int64_t members = 0;   // of the whole batch
  std::string code_version;
};

void WriteShardIdentity(Store& store, const ShardIdentity& identity);
// nullopt for a store that is no shard.
std::optional<ShardIdentity> ReadShardIdentity(Store& store);

struct MergeOptions {
  bool force = false;  // merge a shard of another code version, shard count or batch all the same
  // The batch the shard must belong to (`wmrlab merge` sets the first shard's for the others).
  std::optional<std::string> batch_key;
};

struct MergeResult {
  ShardIdentity shard;
  std::int64_t batch_id = 0;      // in the store merged into
  std::int64_t runs_copied = 0;
  std::int64_t runs_skipped = 0;  // already whole in the store, or not whole in the shard
  std::int64_t members_whole = 0;  // of the merged batch, after this shard
  std::int64_t members = 0;
  std::string batch_status;       // "finished" once every member is whole, else "running"
};

// Thrown for a shard that is refused (corrupt, no shard, another batch or code version); nothing
// of it is merged then.
class MergeRefused : public StoreError {
 public:
  using StoreError::StoreError;
};

// Names `batch_id` (a batch record made before any shard ended: a server's Slurm batch) as the
// batch the shards of `batch_key` merge into.
void RegisterMergedBatch(Store& store, const std::string& batch_key, std::int64_t batch_id, std::int64_t shard_count,
                         const std::string& code_version);
// Sets a batch's status and message (ended_at with a status other than running).
void SetBatchState(Store& store, std::int64_t batch_id, const std::string& status, const std::string& message);

// Checks the shard (PRAGMA integrity_check, schema version, identity), then merges it in one
// transaction on its own connection to the store file `into` (created when missing), which a
// running server may be using: the store is not opened as a Store here, which would mark that
// server's running runs interrupted. A failure (a full disk: SqliteError with SQLITE_FULL)
// leaves `into` as it was.
MergeResult MergeShard(const std::string& into, const std::string& shard_path, const MergeOptions& options);

}  // namespace wmrlab
