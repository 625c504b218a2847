#include "server/storage/store_merge.h"

#include <cstdio>
#include <filesystem>
#include <vector>

#include "server/storage/sqlite_handle.h"

namespace wmrlab {
namespace {

// Beside the versioned schema (see the header): a shard's identity, and the batches a store
// assembled from shards.
constexpr std::string_view kShardTables = R"sql(
  CREATE TABLE IF NOT EXISTS wmrlab_shard (
    batch_key    TEXT NOT NULL,
    batch_id     INTEGER NOT NULL,
    shard_index  INTEGER NOT NULL,
    shard_count  INTEGER NOT NULL,
    members      INTEGER NOT NULL,
    code_version TEXT NOT NULL
  );)sql";
constexpr std::string_view kMergedTables = R"sql(
  CREATE TABLE IF NOT EXISTS main.wmrlab_merged_batches (
    batch_key    TEXT PRIMARY KEY,
    batch_id     INTEGER NOT NULL,
    shard_count  INTEGER NOT NULL,
    code_version TEXT NOT NULL
  );
  CREATE TABLE IF NOT EXISTS main.wmrlab_merged_shards (
    batch_key   TEXT NOT NULL,
    shard_index INTEGER NOT NULL,
    merged_at   INTEGER NOT NULL,
    runs_copied INTEGER NOT NULL,
    PRIMARY KEY (batch_key, shard_index)
  );)sql";

// Links of the research loop to runs, handled by the merge itself (batch_members) or not merged
// (a golden run is chosen per store).
bool IsResearchLink(const std::string& table) { return table == "batch_members" || table == "golden_runs"; }

std::string Quote(const std::string& identifier) {
  std::string quoted = "\"";
  for (char c : identifier) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

struct Column {
  std::string name;
  bool integer_key = false;  // the table's INTEGER PRIMARY KEY (a rowid alias: renumbered)
};

std::vector<Column> Columns(Database& db, const std::string& table) {
  Statement info(db, "SELECT name, pk, upper(type) FROM pragma_table_info(?1, 'main') ORDER BY cid");
  info.Bind(1, std::string_view(table));
  std::vector<Column> columns;
  int keys = 0;
  while (info.Step()) {
    columns.push_back({info.Text(0), info.Integer(1) > 0 && info.Text(2) == "INTEGER"});
    keys += info.Integer(1) > 0 ? 1 : 0;
  }
  if (keys != 1)
    for (Column& column : columns) column.integer_key = false;  // a composite key is no rowid alias
  return columns;
}

// INSERT INTO main.<table> SELECT ... FROM shard.<table> WHERE <link> = ?2, the link column
// set to ?1 and the table's own integer key left to SQLite.
std::string CopySql(Database& db, const std::string& table, const std::string& link) {
  std::string names, values;
  for (const Column& column : Columns(db, table)) {
    if (column.integer_key && column.name != link) continue;
    names += (names.empty() ? "" : ", ") + Quote(column.name);
    values += (values.empty() ? "" : ", ") + (column.name == link ? std::string("?1") : Quote(column.name));
  }
  return "INSERT INTO main." + Quote(table) + " (" + names + ") SELECT " + values + " FROM shard." + Quote(table) +
         " WHERE " + Quote(link) + " = ?2";
}

// The tables whose rows belong to one run (a foreign key to runs), with their link column.
std::vector<std::pair<std::string, std::string>> RunTables(Database& db) {
  Statement tables(db, R"sql(
    SELECT m.name, f."from" FROM main.sqlite_master m, pragma_foreign_key_list(m.name, 'main') f
    WHERE m.type = 'table' AND f."table" = 'runs' ORDER BY m.name)sql");
  std::vector<std::pair<std::string, std::string>> found;
  while (tables.Step())
    if (!IsResearchLink(tables.Text(0))) found.emplace_back(tables.Text(0), tables.Text(1));
  return found;
}

std::optional<ShardIdentity> ReadIdentity(Database& db, const std::string& schema) {
  Statement exists(db, "SELECT count(*) FROM " + schema + ".sqlite_master WHERE type = 'table' AND name = 'wmrlab_shard'");
  exists.Step();
  if (exists.Integer(0) == 0) return std::nullopt;
  Statement select(db, "SELECT batch_key, batch_id, shard_index, shard_count, members, code_version FROM " + schema +
                           ".wmrlab_shard LIMIT 1");
  if (!select.Step()) return std::nullopt;
  return ShardIdentity{select.Text(0), select.Integer(1), select.Integer(2),
                       select.Integer(3), select.Integer(4), select.Text(5)};
}

// Detaches the shard however the merge ends (DETACH fails inside a transaction, so this runs
// after the transaction object is gone).
class Attached {
 public:
  Attached(Database& db, const std::string& path) : db_(db) {
    Statement attach(db, "ATTACH DATABASE ?1 AS shard");
    attach.Bind(1, std::string_view(path)).Run();
  }
  ~Attached() {
    try {
      db_.Execute("DETACH DATABASE shard");
    } catch (const std::exception&) {
      // The connection closes right after; SQLite detaches then.
    }
  }
  Attached(const Attached&) = delete;
  Attached& operator=(const Attached&) = delete;

 private:
  Database& db_;
};

void Refuse(const std::string& shard_path, const std::string& why, const std::string& hint = "") {
  throw MergeRefused("shard " + shard_path + ": " + why + (hint.empty() ? "" : " (" + hint + ")"));
}

}  // namespace

bool IsWholeRunStatus(std::string_view status) {
  return status == "finished" || status == "diverged" || status == "controller_failed" || status == "timeout";
}

std::string BatchKey(std::string_view stored_spec) {
  std::uint64_t hash = 14695981039346656037ULL;
  for (char c : stored_spec) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ULL;
  }
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash));
  return text;
}

void WriteShardIdentity(Store& store, const ShardIdentity& identity) {
  store.Write([&](Database& db) {
    db.Execute(kShardTables);
    db.Execute("DELETE FROM wmrlab_shard");
    Statement insert(db, "INSERT INTO wmrlab_shard VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
    insert.Bind(1, std::string_view(identity.batch_key))
        .Bind(2, identity.batch_id)
        .Bind(3, identity.index)
        .Bind(4, identity.count)
        .Bind(5, identity.members)
        .Bind(6, std::string_view(identity.code_version))
        .Run();
  });
}

void RegisterMergedBatch(Store& store, const std::string& batch_key, std::int64_t batch_id, std::int64_t shard_count,
                         const std::string& code_version) {
  store.Write([&](Database& db) {
    db.Execute(kMergedTables);
    Statement remember(db, "INSERT OR REPLACE INTO main.wmrlab_merged_batches VALUES (?1, ?2, ?3, ?4)");
    remember.Bind(1, std::string_view(batch_key))
        .Bind(2, batch_id)
        .Bind(3, shard_count)
        .Bind(4, std::string_view(code_version))
        .Run();
  });
}

void SetBatchState(Store& store, std::int64_t batch_id, const std::string& status, const std::string& message) {
  store.Write([&](Database& db) {
    Statement update(db, "UPDATE batches SET status = ?2, message = ?3, ended_at = ?4 WHERE id = ?1");
    update.Bind(1, batch_id).Bind(2, std::string_view(status)).Bind(3, std::string_view(message));
    if (status == "running") update.BindNull(4);
    else update.Bind(4, UnixMillisNow());
    update.Run();
  });
}

std::optional<ShardIdentity> ReadShardIdentity(Store& store) {
  std::optional<ShardIdentity> identity;
  store.Read([&](Database& db) { identity = ReadIdentity(db, "main"); });
  return identity;
}

MergeResult MergeShard(const std::string& into, const std::string& shard_path, const MergeOptions& options) {
  if (!std::filesystem::is_regular_file(shard_path)) Refuse(shard_path, "no such file");
  if (!std::filesystem::exists(into)) Store created(into);  // a new store: nobody else has it open
  if (std::filesystem::equivalent(shard_path, into)) Refuse(shard_path, "is the store merged into");
  Database db(into, false);
  db.SetBusyTimeout(kStoreBusyTimeoutMs);
  if (const std::int64_t version = db.QueryInteger("PRAGMA user_version"); version != kStoreSchemaVersion)
    throw MergeRefused("store " + into + " has schema version " + std::to_string(version) + ", this build's is " +
                       std::to_string(kStoreSchemaVersion) + " (open it once with this build's wmrlab serve)");
  db.Execute("PRAGMA synchronous = NORMAL");
  db.Execute("PRAGMA foreign_keys = ON");
  Attached attached(db, shard_path);
  const std::string integrity = db.QueryText("PRAGMA shard.integrity_check");
  if (integrity != "ok") Refuse(shard_path, "fails PRAGMA integrity_check: " + integrity, "run the shard again");
  const std::int64_t version = db.QueryInteger("PRAGMA shard.user_version");
  if (version != kStoreSchemaVersion)
    Refuse(shard_path, "has store schema version " + std::to_string(version) + ", this build's is " +
                           std::to_string(kStoreSchemaVersion), "merge it with the wmrlab that wrote it");
  const auto identity = ReadIdentity(db, "shard");
  if (!identity) Refuse(shard_path, "is no shard (no wmrlab_shard table)", "shards come from wmrlab batch --shard i/N");

  if (options.batch_key && *options.batch_key != identity->batch_key && !options.force)
    Refuse(shard_path, "is a shard of another batch (key " + identity->batch_key + ", not " + *options.batch_key + ")",
           "merge each batch's shards in their own call, or --force");
  MergeResult result;
  result.shard = *identity;
  WriteTransaction transaction(db);
  db.Execute(kMergedTables);
  // The batch as the shard holds it: its document must still give the key the shard claims.
  Statement shard_batch(db, "SELECT spec, json_array_length(plan) FROM shard.batches WHERE id = ?1");
  shard_batch.Bind(1, identity->batch_id);
  if (!shard_batch.Step()) Refuse(shard_path, "names batch " + std::to_string(identity->batch_id) + ", which it does not hold");
  if (BatchKey(shard_batch.Text(0)) != identity->batch_key) Refuse(shard_path, "its batch document does not match its key");
  result.members = shard_batch.Integer(1);

  Statement known(db, "SELECT batch_id, shard_count, code_version FROM main.wmrlab_merged_batches WHERE batch_key = ?1");
  known.Bind(1, std::string_view(identity->batch_key));
  std::optional<std::int64_t> batch_id;
  if (known.Step()) {
    const std::int64_t id = known.Integer(0);
    if (!options.force && known.Integer(1) != identity->count)
      Refuse(shard_path, "is shard " + std::to_string(identity->index) + "/" + std::to_string(identity->count) +
                             " but batch " + std::to_string(id) + " was merged from " + std::to_string(known.Integer(1)) +
                             " shards", "--force merges it all the same");
    if (!options.force && known.Text(2) != identity->code_version)
      Refuse(shard_path, "ran code version " + identity->code_version + ", batch " + std::to_string(id) +
                             " code version " + known.Text(2), "--force merges it all the same");
    Statement still(db, "SELECT count(*) FROM main.batches WHERE id = ?1");
    still.Bind(1, id).Step();
    if (still.Integer(0) > 0) batch_id = id;
  }
  if (!batch_id) {
    std::string names, values;
    for (const Column& column : Columns(db, "batches")) {
      if (column.integer_key) continue;
      names += (names.empty() ? "" : ", ") + Quote(column.name);
      values += (values.empty() ? "" : ", ") + Quote(column.name);
    }
    Statement copy(db, "INSERT INTO main.batches (" + names + ") SELECT " + values + " FROM shard.batches WHERE id = ?1");
    copy.Bind(1, identity->batch_id).Run();
    batch_id = db.LastInsertRowId();
    Statement remember(db, "INSERT OR REPLACE INTO main.wmrlab_merged_batches VALUES (?1, ?2, ?3, ?4)");
    remember.Bind(1, std::string_view(identity->batch_key))
        .Bind(2, *batch_id)
        .Bind(3, identity->count)
        .Bind(4, std::string_view(identity->code_version))
        .Run();
  }
  result.batch_id = *batch_id;

  std::string run_columns;  // a run gets a new id here: its own is left out
  for (const Column& column : Columns(db, "runs"))
    if (!column.integer_key) run_columns += (run_columns.empty() ? "" : ", ") + Quote(column.name);
  Statement copy_run(db, "INSERT INTO main.runs (" + run_columns + ") SELECT " + run_columns +
                             " FROM shard.runs WHERE id = ?1");
  std::vector<Statement> copy_rows;
  for (const auto& [table, link] : RunTables(db)) copy_rows.emplace_back(db, CopySql(db, table, link));
  Statement members(db, R"sql(
    SELECT m.member_index, m.run_id, r.status FROM shard.batch_members m JOIN shard.runs r ON r.id = m.run_id
    WHERE m.batch_id = ?1 ORDER BY m.member_index)sql");
  members.Bind(1, identity->batch_id);
  Statement merged_status(db, R"sql(
    SELECT r.status FROM main.batch_members m JOIN main.runs r ON r.id = m.run_id
    WHERE m.batch_id = ?1 AND m.member_index = ?2)sql");
  Statement link(db, "INSERT OR REPLACE INTO main.batch_members (batch_id, member_index, run_id) VALUES (?1, ?2, ?3)");
  while (members.Step()) {
    const std::int64_t index = members.Integer(0), shard_run = members.Integer(1);
    merged_status.Reset();
    merged_status.Bind(1, *batch_id).Bind(2, index);
    const bool whole_here = merged_status.Step() && IsWholeRunStatus(merged_status.Text(0));
    if (whole_here || !IsWholeRunStatus(members.Text(2))) {
      ++result.runs_skipped;
      continue;
    }
    copy_run.Reset();
    copy_run.Bind(1, shard_run).Run();
    const std::int64_t run_id = db.LastInsertRowId();
    for (Statement& copy : copy_rows) {
      copy.Reset();
      copy.Bind(1, run_id).Bind(2, shard_run).Run();
    }
    link.Reset();
    link.Bind(1, *batch_id).Bind(2, index).Bind(3, run_id).Run();
    ++result.runs_copied;
  }
  Statement record(db, "INSERT OR REPLACE INTO main.wmrlab_merged_shards VALUES (?1, ?2, ?3, ?4)");
  record.Bind(1, std::string_view(identity->batch_key))
      .Bind(2, identity->index)
      .Bind(3, UnixMillisNow())
      .Bind(4, result.runs_copied)
      .Run();

  Statement whole(db, R"sql(
    SELECT count(*) FROM main.batch_members m JOIN main.runs r ON r.id = m.run_id
    WHERE m.batch_id = ?1 AND r.status IN ('finished', 'diverged', 'controller_failed', 'timeout'))sql");
  whole.Bind(1, *batch_id).Step();
  result.members_whole = whole.Integer(0);
  Statement shards(db, "SELECT count(*) FROM main.wmrlab_merged_shards WHERE batch_key = ?1");
  shards.Bind(1, std::string_view(identity->batch_key)).Step();
  const std::int64_t shards_merged = shards.Integer(0);
  const bool complete = result.members_whole >= result.members;
  result.batch_status = complete ? "finished" : "running";
  Statement update(db, "UPDATE main.batches SET status = ?2, message = ?3, ended_at = ?4 WHERE id = ?1");
  update.Bind(1, *batch_id)
      .Bind(2, std::string_view(result.batch_status))
      .Bind(3, std::string_view(std::to_string(result.members_whole) + " of " + std::to_string(result.members) +
                                " members merged from " + std::to_string(shards_merged) + " of " +
                                std::to_string(identity->count) + " shards"));
  if (complete) update.Bind(4, UnixMillisNow());
  else update.BindNull(4);
  update.Run();
  transaction.Commit();
  return result;
}

}  // namespace wmrlab
