#include "server/storage/store.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <system_error>

#include <sqlite3.h>

#include "server/storage/run_metadata.h"
#include "server/storage/store_read_lease.h"
#include "server/storage/store_schema.h"
#include "server/storage/store_space.h"
#include "server/storage/stored_json.h"

namespace wmrlab {

// Sample blobs are the in-memory bytes of the doubles; the store file is then only portable
// between little-endian machines, which is every machine this project targets.
static_assert(std::endian::native == std::endian::little, "sample blobs are stored as little-endian float64");

namespace {

using json = nlohmann::json;

std::span<const std::byte> AsBytes(std::span<const double> values) { return std::as_bytes(values); }

constexpr std::string_view kRunSummaryColumns =
    "id, name, preset, controller, status, message, created_at, started_at, ended_at, code_version, "
    "end_time, sample_count, samples_dropped, steps, wall_seconds";

}  // namespace

std::string_view RunSummaryColumns() { return kRunSummaryColumns; }

RunRecord ReadRunSummary(const Statement& row) {
  // Column order of kRunSummaryColumns.
  RunRecord run;
  run.id = row.Integer(0);
  run.name = row.Text(1);
  run.preset = row.OptionalText(2);
  run.controller = row.Text(3);
  run.status = row.Text(4);
  run.message = row.Text(5);
  run.created_at_ms = row.Integer(6);
  run.started_at_ms = row.OptionalInteger(7);
  run.ended_at_ms = row.OptionalInteger(8);
  run.code_version = row.Text(9);
  if (!row.IsNull(10)) run.end_time = row.Real(10);
  run.sample_count = row.Integer(11);
  run.samples_dropped = row.Integer(12);
  run.steps = row.OptionalInteger(13);
  if (!row.IsNull(14)) run.wall_seconds = row.Real(14);
  return run;
}

namespace {


}  // namespace

const std::vector<std::string>& KnownRunStatuses() {
  static const std::vector<std::string> statuses = {"queued",      "running",      "finished", "stopped", "diverged",
                                                    "controller_failed", "interrupted", "storage_full", "timeout",
                                                    "controller_timeout"};
  return statuses;
}

bool IsKnownRunStatus(std::string_view status) {
  const auto& known = KnownRunStatuses();
  return std::find(known.begin(), known.end(), status) != known.end();
}

bool IsStorageFullError(const std::exception& error) {
  const auto* sqlite = dynamic_cast<const SqliteError*>(&error);
  if (!sqlite) return false;
  const int code = sqlite->code();
  return code == SQLITE_FULL || code == SQLITE_IOERR || code == SQLITE_CANTOPEN;
}

namespace {

// The page size of a store created now (SQLite's default 4 KiB is what stores made before this
// used; they keep it). 16 KiB: a full chunk row (1000 doubles, 8 KB) stays on
// its leaf page, two to a page, instead of spilling into an overflow page as with 4 KiB, and
// every page write, WAL frame and checkpoint copy moves 4x the bytes per system call. Measured
// with bench/bench_store (500k samples x 31 channels, CPU s of ingest, all threads): 4 KiB 0.80,
// 16 KiB 0.46, 32 KiB 0.38 (an earlier measurement: 8 KiB 0.85 where 4 KiB took 1.03). Not 32 KiB: rows of a short run
// (a 600-sample chunk is 4.8 KB) pack 3 to a 16 KiB page either way, and what a delete on a full
// disk writes to the WAL grows with the page size while the store's reserve stays 512 KiB
// (tests/server/storage/storage_full_test.cc and tests/reliability/disk_full_test.py pass with it).
constexpr int kNewStorePageBytes = 16384;

// How much of the store file a read connection maps (address space, not memory).
constexpr std::int64_t kReaderMmapBytes = std::int64_t{1} << 30;

}  // namespace

std::int64_t UnixMillisNow() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Store::Store(const std::string& path) : path_(path) {
  writer_ = std::make_unique<Database>(path, /*create=*/true);
  writer_->SetBusyTimeout(kStoreBusyTimeoutMs);
  // Only a new (empty) file takes it; an existing store keeps the page size it was made with.
  writer_->Execute("PRAGMA page_size = " + std::to_string(kNewStorePageBytes));
  // WAL: readers see the last commit while the writer appends; one fsync per checkpoint rather
  // than per transaction with synchronous=NORMAL (durable across process crashes; a power cut
  // may lose the last transactions, never corrupt the file).
  const std::string mode = writer_->QueryText("PRAGMA journal_mode=WAL");
  if (mode != "wal")
    throw StoreError("store " + path + ": could not enable WAL journal mode (got \"" + mode +
                     "\"); is the file on a network filesystem?");
  ConfigureConnection(*writer_);
  writer_->QueryInteger("PRAGMA journal_size_limit = " + std::to_string(kWalSizeLimitBytes));
  MigrateStoreSchema(*writer_);
  recovered_interrupted_ = MarkInterrupted();
  KeepStoreReserve(path_);
}

Store::~Store() = default;

void Store::ConfigureConnection(Database& db) {
  db.SetBusyTimeout(kStoreBusyTimeoutMs);
  db.Execute("PRAGMA synchronous=NORMAL");
  db.Execute("PRAGMA foreign_keys=ON");
  if (db.QueryInteger("PRAGMA foreign_keys") != 1) throw StoreError("store: SQLite built without foreign keys");
}

Store::ReadLease Store::AcquireReader() {
  {
    std::lock_guard lock(readers_mutex_);
    if (!idle_readers_.empty()) {
      auto db = std::move(idle_readers_.back());
      idle_readers_.pop_back();
      return ReadLease(*this, std::move(db));
    }
  }
  auto db = std::make_unique<Database>(path_, /*create=*/false);
  ConfigureConnection(*db);
  db->Execute("PRAGMA query_only=ON");
  // Pages read straight from a mapping of the file instead of copied by pread into the
  // connection's cache (2 MiB, smaller than one long series): a chunk row on one page is then
  // handed out without a copy. Only the file is mapped (the WAL is read as before), and the
  // file never shrinks under a reader (the store does not VACUUM). Reads only: SQLite writes by
  // pwrite whatever this says.
  db->QueryInteger("PRAGMA mmap_size = " + std::to_string(kReaderMmapBytes));
  return ReadLease(*this, std::move(db));
}

int Store::MarkInterrupted() {
  std::lock_guard lock(write_mutex_);
  WriteTransaction transaction(*writer_);
  // end_time: the last stored sample time, so the run's record says how far it got.
  Statement update(*writer_, R"sql(
    UPDATE runs SET status = 'interrupted',
      message = CASE status WHEN 'running' THEN 'the server stopped while this run was running'
                            ELSE 'the server stopped before this run started' END,
      ended_at = ?1,
      end_time = (SELECT MAX(t_last) FROM samples WHERE samples.run_id = runs.id AND samples.channel = 0)
    WHERE status IN ('queued', 'running'))sql");
  update.Bind(1, UnixMillisNow()).Run();
  const int changed = writer_->Changes();
  // A batch or tuning is driven by the server process that started it; it does not resume.
  for (const char* table : {"batches", "tunings"}) {
    Statement drivers(*writer_, std::string("UPDATE ") + table +
                                    " SET status = 'interrupted', message = 'the server stopped while it ran', "
                                    "ended_at = ?1 WHERE status = 'running'");
    drivers.Bind(1, UnixMillisNow()).Run();
  }
  transaction.Commit();
  return changed;
}

template <typename Operation>
auto Store::Guarded(Operation&& write) -> decltype(write()) {
  try {
    return write();
  } catch (const std::exception& e) {
    if (IsStorageFullError(e)) MarkCannotWrite(e.what());
    throw;
  }
}

std::int64_t Store::CreateRun(const NewRun& run, const json& manifest) {
  return Guarded([&] {
  std::lock_guard lock(write_mutex_);
  WriteTransaction transaction(*writer_);
  Statement insert(*writer_, R"sql(
    INSERT INTO runs (name, preset, controller, scenario, status, created_at, code_version, manifest, note)
    VALUES (?1, ?2, ?3, ?4, 'queued', ?5, ?6, ?7, ?8))sql");
  insert.Bind(1, std::string_view(run.name))
      .Bind(2, run.preset)
      .Bind(3, std::string_view(run.controller))
      .Bind(4, std::string_view(DumpForStorage(run.scenario)))
      .Bind(5, UnixMillisNow())
      .Bind(6, std::string_view(run.code_version));
  if (manifest.is_null()) insert.BindNull(7);
  else insert.Bind(7, std::string_view(DumpForStorage(manifest)));
  insert.Bind(8, std::string_view(run.note));
  insert.Run();
  const std::int64_t id = writer_->LastInsertRowId();
  InsertRunTags(*writer_, id, run.tags);
  transaction.Commit();
  return id;
  });
}

std::unique_ptr<StoreWriteTransaction> Store::BeginWrite() {
  return std::unique_ptr<StoreWriteTransaction>(new StoreWriteTransaction(*this));
}

StoreWriteTransaction::StoreWriteTransaction(Store& store)
    : store_(store), lock_(store.write_mutex_), db_(*store.writer_), transaction_(db_) {}

// Statements are finalized before the transaction member ends it (members die in reverse order).
StoreWriteTransaction::~StoreWriteTransaction() = default;

Statement& StoreWriteTransaction::Cached(std::optional<Statement>& slot, std::string_view sql) {
  if (!slot) slot.emplace(db_, sql);
  else slot->Reset();
  return *slot;
}

void StoreWriteTransaction::MarkRunning(std::int64_t run_id, const std::vector<std::string>& channels,
                                        std::int64_t started_at_ms, const std::vector<std::string>& units) {
  Statement update(db_,
                   "UPDATE runs SET status = 'running', started_at = ?2, channels = ?3, channel_units = ?4 WHERE id = ?1");
  update.Bind(1, run_id)
      .Bind(2, started_at_ms)
      .Bind(3, std::string_view(DumpForStorage(channels)))
      .Bind(4, std::string_view(DumpForStorage(units)))
      .Run();
  if (db_.Changes() != 1) throw StoreError("store: no run " + std::to_string(run_id) + " to mark running");
}

void StoreWriteTransaction::PutChunk(std::int64_t run_id, const ChunkData& chunk) {
  if (chunk.columns.empty() || chunk.columns[0].empty()) return;
  const std::size_t count = chunk.columns[0].size();
  const std::vector<double>& t = chunk.columns[0];
  for (const auto& column : chunk.columns)
    if (column.size() != count) throw StoreError("store: chunk columns of unequal length");
  // Writes every channel's row with `statement` (parameters as below); true when each changed one.
  auto write_rows = [&](Statement& statement) {
    bool all_changed = true;
    for (std::size_t channel = 0; channel < chunk.columns.size(); ++channel) {
      if (channel > 0) statement.Reset();
      statement.Bind(1, run_id)
          .Bind(2, static_cast<std::int64_t>(channel))
          .Bind(3, chunk.chunk_index)
          .Bind(4, chunk.first_seq)
          .Bind(5, static_cast<std::int64_t>(count))
          .Bind(6, t.front())
          .Bind(7, t.back())
          .BindBlobNoCopy(8, AsBytes(chunk.columns[channel]))
          .Run();
      all_changed = all_changed && db_.Changes() == 1;
    }
    return all_changed;
  };
  if (chunk.stored_before && write_rows(Cached(update_chunk_, R"sql(
      UPDATE samples SET first_seq = ?4, count = ?5, t_first = ?6, t_last = ?7, data = ?8
      WHERE run_id = ?1 AND channel = ?2 AND chunk = ?3)sql")))
    return;
  // A partial chunk not found where it was written (never expected) is replaced whole.
  write_rows(chunk.stored_before ? Cached(replace_chunk_, R"sql(
      INSERT OR REPLACE INTO samples (run_id, channel, chunk, first_seq, count, t_first, t_last, data)
      VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8))sql")
                                 : Cached(insert_chunk_, R"sql(
      INSERT INTO samples (run_id, channel, chunk, first_seq, count, t_first, t_last, data)
      VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8))sql"));
}

void StoreWriteTransaction::SetSampleCount(std::int64_t run_id, std::int64_t sample_count,
                                           std::int64_t samples_dropped) {
  Statement& update = Cached(set_count_, "UPDATE runs SET sample_count = ?2, samples_dropped = ?3 WHERE id = ?1");
  update.Bind(1, run_id).Bind(2, sample_count).Bind(3, samples_dropped).Run();
}

void StoreWriteTransaction::AddEvent(std::int64_t run_id, double t, std::string_view kind, const json& data) {
  Statement& insert = Cached(add_event_, "INSERT INTO events (run_id, t, kind, data) VALUES (?1, ?2, ?3, ?4)");
  insert.Bind(1, run_id).Bind(2, t).Bind(3, kind).Bind(4, std::string_view(DumpForStorage(data))).Run();
}

void StoreWriteTransaction::Finish(std::int64_t run_id, std::string_view status, std::string_view message,
                                   double end_time, std::optional<std::int64_t> steps,
                                   std::optional<double> wall_seconds, const json& metrics,
                                   std::int64_t ended_at_ms) {
  if (!IsKnownRunStatus(status)) throw StoreError("store: unknown run status \"" + std::string(status) + "\"");
  Statement update(db_, R"sql(
    UPDATE runs SET status = ?2, message = ?3, end_time = ?4, steps = ?5, wall_seconds = ?6, ended_at = ?7
    WHERE id = ?1)sql");
  update.Bind(1, run_id).Bind(2, status).Bind(3, message);
  if (std::isfinite(end_time)) update.Bind(4, end_time);
  else update.BindNull(4);
  update.Bind(5, steps);
  if (wall_seconds && std::isfinite(*wall_seconds)) update.Bind(6, *wall_seconds);
  else update.BindNull(6);
  update.Bind(7, ended_at_ms).Run();
  if (db_.Changes() != 1) throw StoreError("store: no run " + std::to_string(run_id) + " to finish");
  if (!metrics.is_null()) {
    Statement put(db_, "INSERT OR REPLACE INTO metrics (run_id, data) VALUES (?1, ?2)");
    put.Bind(1, run_id).Bind(2, std::string_view(DumpForStorage(metrics))).Run();
  }
}

void StoreWriteTransaction::Commit() {
  insert_chunk_.reset();
  replace_chunk_.reset();
  update_chunk_.reset();
  add_event_.reset();
  set_count_.reset();
  try {
    transaction_.Commit();
  } catch (const std::exception& e) {
    if (IsStorageFullError(e)) store_.MarkCannotWrite(e.what());
    throw;
  }
}

RunPage Store::ListRuns(const RunQuery& query) {
  std::string where = " WHERE 1";
  std::vector<std::string> texts;  // bound in order, as ?1, ?2 ...
  if (!query.statuses.empty()) {
    where += " AND status IN (";
    for (std::size_t i = 0; i < query.statuses.size(); ++i) {
      where += (i ? ", ?" : "?") + std::to_string(texts.size() + 1);
      texts.push_back(query.statuses[i]);
    }
    where += ")";
  }
  if (query.controller) {
    texts.push_back(*query.controller);
    where += " AND controller = ?" + std::to_string(texts.size());
  }
  if (query.preset) {
    texts.push_back(*query.preset);
    where += " AND preset = ?" + std::to_string(texts.size());
  }
  if (query.name_contains) {
    texts.push_back(ContainsPattern(*query.name_contains));
    where += " AND name LIKE ?" + std::to_string(texts.size()) + " ESCAPE '\\'";
  }

  auto lease = AcquireReader();
  Database& db = *lease;
  ReadTransaction snapshot(db);  // total and page from the same snapshot
  RunPage page;
  {
    Statement count(db, "SELECT COUNT(*) FROM runs" + where);
    for (std::size_t i = 0; i < texts.size(); ++i) count.Bind(static_cast<int>(i + 1), std::string_view(texts[i]));
    count.Step();
    page.total = count.Integer(0);
  }
  Statement select(db, "SELECT " + std::string(kRunSummaryColumns) + " FROM runs" + where + " ORDER BY id DESC LIMIT ?" +
                           std::to_string(texts.size() + 1) + " OFFSET ?" + std::to_string(texts.size() + 2));
  for (std::size_t i = 0; i < texts.size(); ++i) select.Bind(static_cast<int>(i + 1), std::string_view(texts[i]));
  select.Bind(static_cast<int>(texts.size() + 1), static_cast<std::int64_t>(std::max(query.limit, 0)));
  select.Bind(static_cast<int>(texts.size() + 2), static_cast<std::int64_t>(std::max(query.offset, 0)));
  while (select.Step()) page.runs.push_back(ReadRunSummary(select));
  return page;
}

std::optional<RunRecord> Store::GetRun(std::int64_t id) {
  auto lease = AcquireReader();
  Database& db = *lease;
  ReadTransaction snapshot(db);
  Statement select(db, "SELECT " + std::string(kRunSummaryColumns) +
                           ", scenario, channels, manifest, channel_units, note FROM runs WHERE id = ?1");
  select.Bind(1, id);
  if (!select.Step()) return std::nullopt;
  RunRecord run = ReadRunSummary(select);
  run.scenario = ParseStored(select.OptionalText(15));
  json channels = ParseStored(select.OptionalText(16));
  run.manifest = ParseStored(select.OptionalText(17));
  if (channels.is_array())
    for (const auto& name : channels)
      if (name.is_string()) run.channels.push_back(name.get<std::string>());
  const json units = ParseStored(select.OptionalText(18));
  if (units.is_array())
    for (const auto& unit : units) run.channel_units.push_back(unit.is_string() ? unit.get<std::string>() : "");
  run.note = select.Text(19);
  run.tags = ReadRunTags(db, id);

  Statement metrics(db, "SELECT data FROM metrics WHERE run_id = ?1");
  metrics.Bind(1, id);
  if (metrics.Step()) run.metrics = ParseStored(metrics.OptionalText(0));

  Statement events(db, "SELECT COUNT(*) FROM events WHERE run_id = ?1");
  events.Bind(1, id);
  events.Step();
  run.event_count = events.Integer(0);
  return run;
}


std::vector<EventRecord> Store::ListEvents(std::int64_t run_id, std::optional<std::string> kind, int limit,
                                           int offset) {
  auto lease = AcquireReader();
  Database& db = *lease;
  Statement select(db, kind ? "SELECT id, t, kind, data FROM events WHERE run_id = ?1 AND kind = ?4 "
                              "ORDER BY t, id LIMIT ?2 OFFSET ?3"
                            : "SELECT id, t, kind, data FROM events WHERE run_id = ?1 ORDER BY t, id LIMIT ?2 OFFSET ?3");
  select.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(std::max(limit, 0)))
      .Bind(3, static_cast<std::int64_t>(std::max(offset, 0)));
  if (kind) select.Bind(4, std::string_view(*kind));
  std::vector<EventRecord> events;
  while (select.Step()) events.push_back({select.Integer(0), select.Real(1), select.Text(2), ParseStored(select.OptionalText(3))});
  return events;
}

Store::DeleteResult Store::DeleteRun(std::int64_t id) {
  const DeleteResult result = Guarded([&] {
  std::lock_guard lock(write_mutex_);
  WriteTransaction transaction(*writer_);
  Statement status(*writer_, "SELECT status FROM runs WHERE id = ?1");
  status.Bind(1, id);
  if (!status.Step()) return DeleteResult::kNotFound;
  const std::string current = status.Text(0);
  if (current == kStatusQueued || current == kStatusRunning) return DeleteResult::kActive;
  // Samples, metrics and events go with it (ON DELETE CASCADE; foreign_keys is on).
  Statement remove(*writer_, "DELETE FROM runs WHERE id = ?1");
  remove.Bind(1, id).Run();
  transaction.Commit();
  return DeleteResult::kDeleted;
  });
  // A delete is how space comes back: look again at once rather than at the next commit.
  if (result == DeleteResult::kDeleted && (over_cap_.load() || cannot_write_.load())) {
    try {
      // The WAL holds a copy of what changed; folded into the file and truncated, its space
      // returns to the file system too. May report busy (a reader still needs it): then the
      // next checkpoint does it.
      std::lock_guard lock(write_mutex_);
      writer_->QueryInteger("PRAGMA wal_checkpoint(TRUNCATE)");
    } catch (const std::exception&) {
    }
    MeasureSize();
    ProbeWritable();
  }
  return result;
}

void Store::Write(const std::function<void(Database&)>& work) {
  Guarded([&] {
    std::lock_guard lock(write_mutex_);
    WriteTransaction transaction(*writer_);
    work(*writer_);
    transaction.Commit();
  });
}


void Store::Read(const std::function<void(Database&)>& work) {
  auto lease = AcquireReader();
  ReadTransaction snapshot(*lease);
  work(*lease);
}

std::string Store::IntegrityCheck() {
  auto lease = AcquireReader();
  Database& db = *lease;
  std::string problems;
  {
    Statement check(db, "PRAGMA integrity_check");
    while (check.Step()) {
      const std::string line = check.Text(0);
      if (line != "ok") problems += (problems.empty() ? "" : "\n") + line;
    }
  }
  {
    Statement check(db, "PRAGMA foreign_key_check");
    while (check.Step())
      problems += (problems.empty() ? "" : "\n") + std::string("foreign key violation in ") + check.Text(0) +
                  " rowid " + std::to_string(check.Integer(1));
  }
  return problems.empty() ? "ok" : problems;
}

int Store::schema_version() {
  auto lease = AcquireReader();
  return static_cast<int>((*lease).QueryInteger("PRAGMA user_version"));
}

}  // namespace wmrlab
