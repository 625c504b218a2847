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

#include "server/api/json_output.h"

namespace wmrlab {

// Sample blobs are the in-memory bytes of the doubles; the store file is then only portable
// between little-endian machines, which is every machine this project targets.
static_assert(std::endian::native == std::endian::little, "sample blobs are stored as little-endian float64");

namespace {

using json = nlohmann::json;

std::string DumpForStorage(const json& value) {
  // Invalid UTF-8 (user strings) is replaced, never thrown on; NaN and ±Inf (a diverged run's
  // metrics) are stored as the strings "NaN" / "Infinity" / "-Infinity" that the API hands out,
  // so what is read back still says which value was not finite (null would read as "absent").
  return DumpJson(value);
}

json ParseStored(const std::optional<std::string>& text) {
  if (!text || text->empty()) return nullptr;
  // Stored by us with DumpForStorage; a parse failure means a corrupted row, reported as null
  // rather than failing the whole request.
  return json::parse(*text, nullptr, /*allow_exceptions=*/false);
}

// Schema migrations: kMigrations[i] moves the schema from version i to i + 1.
const std::vector<std::function<void(Database&)>>& Migrations() {
  static const std::vector<std::function<void(Database&)>> migrations = {
      [](Database& db) {
        db.Execute(R"sql(
          CREATE TABLE runs (
            id              INTEGER PRIMARY KEY AUTOINCREMENT,  -- never reused after a delete
            name            TEXT NOT NULL,
            preset          TEXT,
            controller      TEXT NOT NULL,
            scenario        TEXT NOT NULL,                      -- JSON
            status          TEXT NOT NULL,
            message         TEXT NOT NULL DEFAULT '',
            created_at      INTEGER NOT NULL,                   -- Unix ms
            started_at      INTEGER,
            ended_at        INTEGER,
            code_version    TEXT NOT NULL,
            end_time        REAL,                               -- simulated s
            channels        TEXT NOT NULL DEFAULT '[]',         -- JSON array of names, sample order
            sample_count    INTEGER NOT NULL DEFAULT 0,
            samples_dropped INTEGER NOT NULL DEFAULT 0,
            steps           INTEGER,
            wall_seconds    REAL
          );
          CREATE INDEX runs_by_status ON runs(status);
          CREATE INDEX runs_by_controller ON runs(controller);
          CREATE INDEX runs_by_preset ON runs(preset);

          -- One row per (run, channel, chunk): `count` consecutive samples of one channel as
          -- little-endian float64 in `data`. t_first/t_last bound the chunk's times.
          CREATE TABLE samples (
            run_id    INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
            channel   INTEGER NOT NULL,
            chunk     INTEGER NOT NULL,
            first_seq INTEGER NOT NULL,
            count     INTEGER NOT NULL,
            t_first   REAL NOT NULL,
            t_last    REAL NOT NULL,
            data      BLOB NOT NULL
          );
          CREATE UNIQUE INDEX samples_by_run ON samples(run_id, channel, chunk);

          CREATE TABLE metrics (
            run_id INTEGER PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE,
            data   TEXT NOT NULL
          );

          CREATE TABLE events (
            id     INTEGER PRIMARY KEY,
            run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
            t      REAL NOT NULL,
            kind   TEXT NOT NULL,
            data   TEXT NOT NULL
          );
          CREATE INDEX events_by_run ON events(run_id, t);
        )sql");
      },
      // 1 -> 2: the research loop (docs/research-api.md): run manifests, golden runs per preset,
      // batches with their members, tunings with their trials, presets promoted from runs.
      [](Database& db) {
        db.Execute(R"sql(
          ALTER TABLE runs ADD COLUMN manifest TEXT;            -- JSON; null for runs made before v2

          CREATE TABLE golden_runs (
            preset  TEXT PRIMARY KEY,
            run_id  INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
            set_at  INTEGER NOT NULL                            -- Unix ms
          );

          CREATE TABLE batches (
            id         INTEGER PRIMARY KEY AUTOINCREMENT,
            name       TEXT NOT NULL,
            spec       TEXT NOT NULL,                           -- JSON, as posted
            plan       TEXT NOT NULL,                           -- JSON array of members {values, seed}
            status     TEXT NOT NULL,                           -- running, finished, cancelled, interrupted
            message    TEXT NOT NULL DEFAULT '',
            created_at INTEGER NOT NULL,
            ended_at   INTEGER
          );
          -- A member gets its row when its run is created; the run keeps its own status.
          CREATE TABLE batch_members (
            batch_id     INTEGER NOT NULL REFERENCES batches(id) ON DELETE CASCADE,
            member_index INTEGER NOT NULL,
            run_id       INTEGER REFERENCES runs(id) ON DELETE SET NULL,
            PRIMARY KEY (batch_id, member_index)
          );
          CREATE INDEX batch_members_by_run ON batch_members(run_id);

          CREATE TABLE tunings (
            id         INTEGER PRIMARY KEY AUTOINCREMENT,
            name       TEXT NOT NULL,
            spec       TEXT NOT NULL,
            status     TEXT NOT NULL,                           -- running, finished, cancelled, failed, interrupted
            message    TEXT NOT NULL DEFAULT '',
            created_at INTEGER NOT NULL,
            ended_at   INTEGER
          );
          CREATE TABLE tuning_trials (
            tuning_id   INTEGER NOT NULL REFERENCES tunings(id) ON DELETE CASCADE,
            trial_index INTEGER NOT NULL,
            gains       TEXT NOT NULL,                          -- JSON pointer -> value
            objective   REAL,                                   -- null: not finite
            status      TEXT NOT NULL,                          -- finished, or why it was penalised
            run_ids     TEXT NOT NULL,                          -- JSON array
            PRIMARY KEY (tuning_id, trial_index)
          );

          CREATE TABLE promoted_presets (
            name       TEXT PRIMARY KEY,
            scenario   TEXT NOT NULL,                           -- JSON
            source_run INTEGER,
            created_at INTEGER NOT NULL
          );
        )sql");
      },
      // 2 -> 3: each channel's SI unit next to its name (sim/sink.h's ChannelLayout).
      [](Database& db) {
        db.Execute("ALTER TABLE runs ADD COLUMN channel_units TEXT NOT NULL DEFAULT '[]';  -- JSON array, as channels");
      },
  };
  return migrations;
}

void Migrate(Database& db) {
  const auto& migrations = Migrations();
  static_assert(kStoreSchemaVersion == 3, "add a migration when the schema version changes");
  while (true) {
    WriteTransaction transaction(db);  // re-read inside the lock: another process may migrate too
    const std::int64_t version = db.QueryInteger("PRAGMA user_version");
    if (version > kStoreSchemaVersion)
      throw StoreError("store " + db.path() + " has schema version " + std::to_string(version) +
                       ", newer than this build's " + std::to_string(kStoreSchemaVersion) +
                       "; use a newer wmrlab or another database file");
    if (version == kStoreSchemaVersion) {
      transaction.Commit();
      return;
    }
    migrations[static_cast<std::size_t>(version)](db);
    // user_version lives in the file header and is written inside this transaction.
    db.Execute("PRAGMA user_version = " + std::to_string(version + 1));
    transaction.Commit();
  }
}

std::span<const std::byte> AsBytes(std::span<const double> values) { return std::as_bytes(values); }

// Appends the doubles of `blob` (count values) to `out`.
void AppendDoubles(std::span<const std::byte> blob, std::int64_t count, std::vector<double>& out,
                   std::int64_t run_id, int channel) {
  const std::size_t expected = static_cast<std::size_t>(count) * sizeof(double);
  if (blob.size() != expected)
    throw StoreError("store: run " + std::to_string(run_id) + " channel " + std::to_string(channel) +
                     " has a chunk of " + std::to_string(blob.size()) + " bytes, expected " +
                     std::to_string(expected));
  const std::size_t offset = out.size();
  out.resize(offset + static_cast<std::size_t>(count));
  std::memcpy(out.data() + offset, blob.data(), expected);
}

// Chooses, within [begin, end), the index of the minimum and of the maximum of `column`,
// preferring finite values (NaN only if the bucket holds nothing else).
std::pair<std::size_t, std::size_t> MinMaxIndices(const std::vector<double>& column, std::size_t begin,
                                                  std::size_t end) {
  std::size_t lo = begin, hi = begin;
  for (std::size_t i = begin; i < end; ++i) {
    const double v = column[i];
    if (std::isnan(v)) continue;
    if (std::isnan(column[lo]) || v < column[lo]) lo = i;
    if (std::isnan(column[hi]) || v > column[hi]) hi = i;
  }
  return {lo, hi};
}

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

constexpr std::string_view kRunSummaryColumns =
    "id, name, preset, controller, status, message, created_at, started_at, ended_at, code_version, "
    "end_time, sample_count, samples_dropped, steps, wall_seconds";

// LIKE pattern matching `text` literally anywhere, with '\' as the escape character.
std::string ContainsPattern(const std::string& text) {
  std::string pattern = "%";
  for (char c : text) {
    if (c == '%' || c == '_' || c == '\\') pattern += '\\';
    pattern += c;
  }
  return pattern + "%";
}

// Room kept beside the store for a full disk: a file of kReserveBytes, deleted when a write
// fails for lack of space, so that the final records of the runs it ends, deletes and the
// probe's commit can still be written; made again once the store can write.
constexpr std::uintmax_t kReserveBytes = std::uintmax_t{512} << 10;

std::string ReservePath(const std::string& store_path) { return store_path + "-reserve"; }

void KeepReserve(const std::string& store_path) {
  const std::string path = ReservePath(store_path);
  std::error_code ec;
  if (std::filesystem::file_size(path, ec) == kReserveBytes && !ec) return;
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    const std::string block(std::size_t{64} << 10, '\0');  // written, not sparse: the blocks are really held
    for (std::uintmax_t written = 0; out && written < kReserveBytes; written += block.size())
      out.write(block.data(), static_cast<std::streamsize>(block.size()));
    out.flush();
    if (out) return;
  }
  std::filesystem::remove(path, ec);  // a partial reserve holds space nobody counts on
}

void ReleaseReserve(const std::string& store_path) {
  std::error_code ec;
  std::filesystem::remove(ReservePath(store_path), ec);
}

}  // namespace

const std::vector<std::string>& KnownRunStatuses() {
  static const std::vector<std::string> statuses = {"queued",      "running",      "finished", "stopped", "diverged",
                                                    "controller_failed", "interrupted", "storage_full", "timeout"};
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

std::int64_t UnixMillisNow() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// A read connection borrowed from the pool and returned on destruction.
class Store::ReadLease {
 public:
  ReadLease(Store& store, std::unique_ptr<Database> db) : store_(store), db_(std::move(db)) {}
  ReadLease(ReadLease&& other) noexcept : store_(other.store_), db_(std::move(other.db_)) {}
  ~ReadLease() {
    if (!db_) return;
    std::lock_guard lock(store_.readers_mutex_);
    constexpr std::size_t kMaxIdleReaders = 4;
    if (store_.idle_readers_.size() < kMaxIdleReaders) store_.idle_readers_.push_back(std::move(db_));
  }
  Database& operator*() { return *db_; }

 private:
  Store& store_;
  std::unique_ptr<Database> db_;
};

Store::Store(const std::string& path) : path_(path) {
  writer_ = std::make_unique<Database>(path, /*create=*/true);
  writer_->SetBusyTimeout(kStoreBusyTimeoutMs);
  // WAL: readers see the last commit while the writer appends; one fsync per checkpoint rather
  // than per transaction with synchronous=NORMAL (durable across process crashes; a power cut
  // may lose the last transactions, never corrupt the file).
  const std::string mode = writer_->QueryText("PRAGMA journal_mode=WAL");
  if (mode != "wal")
    throw StoreError("store " + path + ": could not enable WAL journal mode (got \"" + mode +
                     "\"); is the file on a network filesystem?");
  ConfigureConnection(*writer_);
  writer_->QueryInteger("PRAGMA journal_size_limit = " + std::to_string(kWalSizeLimitBytes));
  Migrate(*writer_);
  recovered_interrupted_ = MarkInterrupted();
  KeepReserve(path_);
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
    INSERT INTO runs (name, preset, controller, scenario, status, created_at, code_version, manifest)
    VALUES (?1, ?2, ?3, ?4, 'queued', ?5, ?6, ?7))sql");
  insert.Bind(1, std::string_view(run.name))
      .Bind(2, run.preset)
      .Bind(3, std::string_view(run.controller))
      .Bind(4, std::string_view(DumpForStorage(run.scenario)))
      .Bind(5, UnixMillisNow())
      .Bind(6, std::string_view(run.code_version));
  if (manifest.is_null()) insert.BindNull(7);
  else insert.Bind(7, std::string_view(DumpForStorage(manifest)));
  insert.Run();
  const std::int64_t id = writer_->LastInsertRowId();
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
  Statement& put = Cached(put_chunk_, R"sql(
    INSERT OR REPLACE INTO samples (run_id, channel, chunk, first_seq, count, t_first, t_last, data)
    VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8))sql");
  for (std::size_t channel = 0; channel < chunk.columns.size(); ++channel) {
    const std::vector<double>& column = chunk.columns[channel];
    if (column.size() != count) throw StoreError("store: chunk columns of unequal length");
    if (channel > 0) put.Reset();
    put.Bind(1, run_id)
        .Bind(2, static_cast<std::int64_t>(channel))
        .Bind(3, chunk.chunk_index)
        .Bind(4, chunk.first_seq)
        .Bind(5, static_cast<std::int64_t>(count))
        .Bind(6, t.front())
        .Bind(7, t.back())
        .BindBlob(8, AsBytes(column))
        .Run();
  }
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
  put_chunk_.reset();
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
  Statement select(db, "SELECT " + std::string(kRunSummaryColumns) + ", scenario, channels, manifest, channel_units FROM runs WHERE id = ?1");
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

  Statement metrics(db, "SELECT data FROM metrics WHERE run_id = ?1");
  metrics.Bind(1, id);
  if (metrics.Step()) run.metrics = ParseStored(metrics.OptionalText(0));

  Statement events(db, "SELECT COUNT(*) FROM events WHERE run_id = ?1");
  events.Bind(1, id);
  events.Step();
  run.event_count = events.Integer(0);
  return run;
}

UnknownChannelError::UnknownChannelError(std::string channel, std::vector<std::string> available)
    : StoreError("no channel \"" + channel + "\""), channel_(std::move(channel)), available_(std::move(available)) {}

namespace {

// A series' channels resolved against the run's layout: "t" (index 0 by the sink contract)
// first, then those asked for (all when none), each once.
struct ResolvedChannels {
  std::vector<std::string> names;
  std::vector<int> indices;
  std::int64_t total_samples = 0;
  bool started = false;  // the run has a layout (it has begun recording)
};

std::optional<ResolvedChannels> ResolveSeriesChannels(Database& db, std::int64_t run_id,
                                                      const std::vector<std::string>& asked) {
  Statement run(db, "SELECT channels, sample_count FROM runs WHERE id = ?1");
  run.Bind(1, run_id);
  if (!run.Step()) return std::nullopt;
  std::vector<std::string> layout;
  const json channels_json = ParseStored(run.OptionalText(0));
  if (channels_json.is_array())
    for (const auto& name : channels_json) layout.push_back(name.is_string() ? name.get<std::string>() : "");

  ResolvedChannels resolved;
  resolved.total_samples = run.Integer(1);
  resolved.started = !layout.empty();
  resolved.indices = {0};
  resolved.names.push_back(layout.empty() ? "t" : layout[0]);
  const std::vector<std::string>& wanted = asked.empty() ? layout : asked;
  for (const auto& name : wanted) {
    auto it = std::find(layout.begin(), layout.end(), name);
    if (it == layout.end()) throw UnknownChannelError(name, layout);
    const int index = static_cast<int>(it - layout.begin());
    if (std::find(resolved.indices.begin(), resolved.indices.end(), index) != resolved.indices.end()) continue;
    resolved.indices.push_back(index);
    resolved.names.push_back(name);
  }
  return resolved;
}

}  // namespace

std::optional<Series> Store::GetSeries(std::int64_t run_id, const SeriesQuery& query) {
  if (query.max_points && *query.max_points < 2) throw StoreError("max_points must be at least 2");
  auto lease = AcquireReader();
  Database& db = *lease;
  ReadTransaction snapshot(db);

  auto resolved = ResolveSeriesChannels(db, run_id, query.channels);
  if (!resolved) return std::nullopt;
  Series series;
  series.total_samples = resolved->total_samples;
  series.channels = std::move(resolved->names);
  const std::vector<int> indices = std::move(resolved->indices);
  series.columns.resize(indices.size());
  if (!resolved->started) return series;  // not started: no samples

  // Chunks overlapping the window, judged by their t range; then samples trimmed exactly.
  const double t_from = query.t_from.value_or(-HUGE_VAL);
  const double t_to = query.t_to.value_or(HUGE_VAL);
  Statement read(db, R"sql(
    SELECT count, data FROM samples
    WHERE run_id = ?1 AND channel = ?2 AND t_last >= ?3 AND t_first <= ?4
    ORDER BY chunk)sql");
  for (std::size_t k = 0; k < indices.size(); ++k) {
    if (k > 0) read.Reset();
    read.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(indices[k])).Bind(3, t_from).Bind(4, t_to);
    while (read.Step()) AppendDoubles(read.Blob(1), read.Integer(0), series.columns[k], run_id, indices[k]);
    if (series.columns[k].size() != series.columns[0].size())
      throw StoreError("store: run " + std::to_string(run_id) + " channel " + series.channels[k] +
                       " has a different sample count than t");
  }

  // Exact trim on t (t increases with seq).
  const std::vector<double>& t = series.columns[0];
  const auto begin = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), t_from) - t.begin());
  const auto end = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t_to) - t.begin());
  if (begin > 0 || end < t.size()) {
    for (auto& column : series.columns) {
      column.erase(column.begin() + static_cast<std::ptrdiff_t>(end), column.end());
      column.erase(column.begin(), column.begin() + static_cast<std::ptrdiff_t>(begin));
    }
  }
  const std::size_t n = series.columns[0].size();
  series.window_samples = n;

  if (query.max_points && n > *query.max_points) {
    const std::size_t buckets = *query.max_points / 2;
    std::vector<std::vector<double>> reduced(series.columns.size());
    for (auto& column : reduced) column.reserve(2 * buckets);
    for (std::size_t b = 0; b < buckets; ++b) {
      // n > max_points >= 2 * buckets, so every bucket holds at least two samples.
      const std::size_t first = b * n / buckets;
      const std::size_t last = (b + 1) * n / buckets;  // exclusive
      reduced[0].push_back(series.columns[0][first]);
      reduced[0].push_back(series.columns[0][last - 1]);
      for (std::size_t c = 1; c < series.columns.size(); ++c) {
        const auto [lo, hi] = MinMaxIndices(series.columns[c], first, last);
        reduced[c].push_back(series.columns[c][std::min(lo, hi)]);
        reduced[c].push_back(series.columns[c][std::max(lo, hi)]);
      }
    }
    series.columns = std::move(reduced);
    series.downsampled = true;
  }
  return series;
}

std::optional<SeriesPlan> Store::PlanSeries(std::int64_t run_id, const SeriesQuery& query) {
  auto lease = AcquireReader();
  Database& db = *lease;
  ReadTransaction snapshot(db);
  auto resolved = ResolveSeriesChannels(db, run_id, query.channels);
  if (!resolved) return std::nullopt;
  SeriesPlan plan;
  plan.channels = std::move(resolved->names);
  plan.channel_indices = std::move(resolved->indices);
  plan.total_samples = resolved->total_samples;
  if (!resolved->started) return plan;

  // The chunks overlapping the window as GetSeries selects them; a boundary chunk (one that
  // reaches outside the window) is trimmed exactly on its t values, as GetSeries trims.
  const double t_from = query.t_from.value_or(-HUGE_VAL);
  const double t_to = query.t_to.value_or(HUGE_VAL);
  Statement index(db, R"sql(
    SELECT chunk, count, t_first, t_last FROM samples
    WHERE run_id = ?1 AND channel = ?2 AND t_last >= ?3 AND t_first <= ?4
    ORDER BY chunk)sql");
  index.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(plan.channel_indices[0])).Bind(3, t_from).Bind(4, t_to);
  Statement boundary(db, "SELECT count, data FROM samples WHERE run_id = ?1 AND channel = ?2 AND chunk = ?3");
  std::vector<double> t;
  while (index.Step()) {
    SeriesChunkSpan span{index.Integer(0), 0, static_cast<std::size_t>(index.Integer(1))};
    if (index.Real(2) < t_from || index.Real(3) > t_to) {
      boundary.Reset();
      boundary.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(plan.channel_indices[0])).Bind(3, span.chunk);
      if (!boundary.Step()) continue;
      t.clear();
      AppendDoubles(boundary.Blob(1), boundary.Integer(0), t, run_id, plan.channel_indices[0]);
      const auto begin = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), t_from) - t.begin());
      const auto end = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t_to) - t.begin());
      span.skip = begin;
      span.take = end > begin ? end - begin : 0;
    }
    if (span.take == 0) continue;
    plan.window_samples += span.take;
    plan.chunks.push_back(span);
  }
  return plan;
}

void Store::ReadSeriesChunks(std::int64_t run_id, int channel_index, std::span<const SeriesChunkSpan> spans,
                             std::vector<double>& out) {
  if (spans.empty()) return;
  auto lease = AcquireReader();
  Database& db = *lease;
  Statement read(db, R"sql(
    SELECT chunk, count, data FROM samples
    WHERE run_id = ?1 AND channel = ?2 AND chunk BETWEEN ?3 AND ?4
    ORDER BY chunk)sql");
  read.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(channel_index)).Bind(3, spans.front().chunk)
      .Bind(4, spans.back().chunk);
  std::size_t next = 0;
  std::vector<double> values;
  auto changed = [&] {
    return StoreError("store: run " + std::to_string(run_id) + " channel " + std::to_string(channel_index) +
                      " changed while being read (deleted?)");
  };
  while (next < spans.size() && read.Step()) {
    const std::int64_t chunk = read.Integer(0);
    if (chunk < spans[next].chunk) continue;  // outside the window (a boundary chunk with nothing inside)
    if (chunk > spans[next].chunk) throw changed();
    values.clear();
    AppendDoubles(read.Blob(2), read.Integer(1), values, run_id, channel_index);
    const SeriesChunkSpan& span = spans[next];
    if (values.size() < span.skip + span.take) throw changed();
    out.insert(out.end(), values.begin() + static_cast<std::ptrdiff_t>(span.skip),
               values.begin() + static_cast<std::ptrdiff_t>(span.skip + span.take));
    ++next;
  }
  if (next < spans.size()) throw changed();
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

void Store::SetMaxBytes(std::int64_t max_bytes) {
  max_bytes_.store(std::max<std::int64_t>(max_bytes, 0));
  MeasureSize();
}

std::int64_t Store::MeasureSize() {
  std::int64_t size = 0;
  try {
    std::lock_guard lock(write_mutex_);
    const std::int64_t pages = writer_->QueryInteger("PRAGMA page_count");
    const std::int64_t free_pages = writer_->QueryInteger("PRAGMA freelist_count");
    size = std::max<std::int64_t>(pages - free_pages, 0) * writer_->QueryInteger("PRAGMA page_size");
  } catch (const std::exception&) {
    return last_size_.load();  // keep the last figure; a failing disk is reported by the writes
  }
  std::error_code ec;
  const auto wal = std::filesystem::file_size(path_ + "-wal", ec);
  if (!ec) size += static_cast<std::int64_t>(wal);
  last_size_.store(size);
  const std::int64_t cap = max_bytes_.load();
  over_cap_.store(cap > 0 && size >= cap);
  return size;
}

void Store::MarkCannotWrite(const std::string& reason) {
  std::lock_guard lock(state_mutex_);
  if (!cannot_write_.load()) {
    std::fprintf(stderr, "wmrlab store: cannot write, refusing new work: %s\n", reason.c_str());
    ReleaseReserve(path_);  // room for the final records, deletes and the probe
  }
  cannot_write_reason_ = reason;
  cannot_write_.store(true);
  last_probe_ = std::chrono::steady_clock::now();
}

std::string Store::write_state() const {
  if (cannot_write_.load()) return "storage_full";
  if (over_cap_.load()) return "over_size_cap";
  return "ok";
}

std::optional<std::string> Store::WriteRefusal(bool probe) {
  if (probe && (cannot_write_.load() || over_cap_.load())) {
    bool due = false;
    {
      std::lock_guard lock(state_mutex_);
      const auto now = std::chrono::steady_clock::now();
      due = now - last_probe_ >= kProbeInterval;
      if (due) last_probe_ = now;
    }
    if (due) {
      if (over_cap_.load()) MeasureSize();
      if (cannot_write_.load()) ProbeNow();
    }
  }
  if (cannot_write_.load()) {
    std::lock_guard lock(state_mutex_);
    return "the store cannot write (" + cannot_write_reason_ + "); free space on its file system (" + path_ +
           ") or delete runs";
  }
  if (over_cap_.load())
    return "the store holds " + std::to_string(last_size_.load()) + " bytes, at or above its cap of " +
           std::to_string(max_bytes_.load()) + " bytes (--max-store-bytes); delete runs to make room";
  return std::nullopt;
}

bool Store::ProbeWritable() {
  if (!cannot_write_.load()) return true;
  {
    std::lock_guard lock(state_mutex_);
    last_probe_ = std::chrono::steady_clock::now();
  }
  return ProbeNow();
}

bool Store::ProbeNow() {
  std::error_code ec;
  const std::filesystem::path directory = std::filesystem::absolute(path_, ec).parent_path();
  const auto space = std::filesystem::space(directory, ec);
  if (ec) return false;
  try {
    std::lock_guard lock(write_mutex_);
    // Room = the file system's free space plus the store's own free pages (a delete frees
    // pages inside the file, which new samples reuse), beyond the reserve it must take back.
    const auto free_pages = static_cast<std::uintmax_t>(
        writer_->QueryInteger("PRAGMA freelist_count") * writer_->QueryInteger("PRAGMA page_size"));
    if (space.available + free_pages < static_cast<std::uintmax_t>(kProbeFreeBytes) + kReserveBytes) return false;
    WriteTransaction transaction(*writer_);
    // Rewriting the header's user_version dirties one page: the smallest write that must reach
    // the WAL, so a commit proves the file system takes writes again.
    const std::int64_t version = writer_->QueryInteger("PRAGMA user_version");
    writer_->Execute("PRAGMA user_version = " + std::to_string(version));
    transaction.Commit();
  } catch (const std::exception&) {
    return false;
  }
  KeepReserve(path_);
  {
    std::lock_guard lock(state_mutex_);
    cannot_write_reason_.clear();
    cannot_write_.store(false);
  }
  std::fprintf(stderr, "wmrlab store: writable again\n");
  return true;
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
