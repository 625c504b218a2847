#pragma once
// The SQLite store of runs: their scenario, status, channel layout, sampled time series, metrics
// and events. One file, WAL mode (readers never block the writer nor each other), writes in
// BEGIN IMMEDIATE transactions, a busy timeout on every connection, schema versioned with
// PRAGMA user_version and migrated at open. Every SQLite failure reaches the caller as a
// SqliteError with SQLite's message; misuse (unknown run) as StoreError.
//
// Sample layout: chunked column blobs. A run's samples are cut into chunks of up to
// kSamplesPerChunk consecutive samples; each (chunk, channel) is one row holding that channel's
// values as raw little-endian float64 (bench/bench_store measures ingest and reads against one
// row per sample; bench/README.md has the figures).
// Chunks win on both counts: one row per 1000 values instead of one per sample (B-tree and
// per-row costs vanish), and a series read touches only the channels asked for. The price, that
// the newest partial chunk is rewritten on each commit until full, is small (see StoreWriter).
//
// A full disk: every write that fails with SQLITE_FULL, SQLITE_IOERR or SQLITE_CANTOPEN (SQLite
// maps ENOSPC to SQLITE_FULL; IOERR and CANTOPEN are what a full disk gives when the WAL or its
// index cannot grow) puts the store in a "cannot write" state, reported by WriteRefusal(); the
// HTTP write routes answer 507 then (server/api/writable_store.h). SQLite rolls such a transaction
// back (or we do), so what was committed before stays readable. Beside the file the store keeps
// a reserve, <file>-reserve of 512 KiB, deleted the moment it cannot write: that room lets the
// final records of the runs it ends, deletes and the probe still commit on a full disk. The
// state ends when a probe succeeds: the file system's free space plus the store's free pages at
// least kProbeFreeBytes beyond the reserve (which is then made again), and a one-page write
// transaction that commits; tried at most every kProbeInterval (by the HTTP guard, the store
// writer and the run manager's watchdog). A size cap (SetMaxBytes) works the same way: at or
// above it, new work is refused, running runs are ended and their further samples not written;
// deleting runs frees pages (MeasureSize counts the pages in use, not the free list) and lifts it.
//
// Thread safety: one write connection behind a mutex (the StoreWriter thread and the HTTP
// handlers that create or delete runs share it); reads use a small pool of read connections,
// so HTTP reads proceed while the writer commits.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/storage/sqlite_handle.h"

namespace wmrlab {

class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A series asked for a channel the run did not record.
class UnknownChannelError : public StoreError {
 public:
  UnknownChannelError(std::string channel, std::vector<std::string> available);
  const std::string& channel() const { return channel_; }
  const std::vector<std::string>& available() const { return available_; }

 private:
  std::string channel_;
  std::vector<std::string> available_;
};

inline constexpr std::size_t kSamplesPerChunk = 1000;
inline constexpr int kStoreSchemaVersion = 5;  // 4: run labels (issue 12), 5: studies (issue 16)
inline constexpr int kStoreBusyTimeoutMs = 5000;
inline constexpr std::int64_t kDefaultMaxStoreBytes = std::int64_t{8} << 30;  // 8 GiB
// Free space a full file system must show again before the store probes it as writable: room
// for the final records of the runs it ended and a first chunk of a new one.
inline constexpr std::int64_t kProbeFreeBytes = std::int64_t{1} << 20;
inline constexpr std::chrono::milliseconds kProbeInterval{1000};
// The WAL file is truncated to this after a checkpoint, so the space it held returns to the
// file system (and counts against the size cap no longer than it must).
inline constexpr std::int64_t kWalSizeLimitBytes = std::int64_t{16} << 20;

// True for the SQLite errors a full (or failing) disk gives.
bool IsStorageFullError(const std::exception& error);

// Run status as stored: the two lifecycle states before a RunStatus exists, then the RunStatus
// names (sim/run_status.h).
inline constexpr std::string_view kStatusQueued = "queued";
inline constexpr std::string_view kStatusRunning = "running";
const std::vector<std::string>& KnownRunStatuses();
bool IsKnownRunStatus(std::string_view status);

struct NewRun {
  std::string name;
  std::optional<std::string> preset;  // the preset it was made from, if any
  std::string controller;             // controller type ("rmpc", "cascade", ...)
  nlohmann::json scenario;            // the validated scenario
  std::string code_version;
  // Run labels (server/storage/run_metadata.h bounds them): free text and tags. ({}: an
  // aggregate initialisation that leaves them out draws no missing-initializer warning.)
  std::string note{};
  std::vector<std::string> tags{};
};

struct RunRecord {
  std::int64_t id = 0;
  std::string name;
  std::optional<std::string> preset;
  std::string controller;
  std::string status;
  std::string message;
  std::int64_t created_at_ms = 0;  // Unix time, ms
  std::optional<std::int64_t> started_at_ms;
  std::optional<std::int64_t> ended_at_ms;
  std::string code_version;
  std::optional<double> end_time;  // simulated seconds reached (null until it ended)
  std::int64_t sample_count = 0;
  std::int64_t samples_dropped = 0;  // recorded but not stored (a full disk, the size cap, a writer failure)
  std::optional<std::int64_t> steps;
  std::optional<double> wall_seconds;
  std::string note;               // labels (server/storage/run_metadata.h); filled by GetRun and
  std::vector<std::string> tags;  // the run query (server/research/run_query.h), not ListRuns
  // Filled by GetRun only (ListRuns leaves them empty/null to stay light).
  nlohmann::json scenario;
  std::vector<std::string> channels;
  std::vector<std::string> channel_units;  // one per channel ("" unknown); empty for runs before schema 3
  nlohmann::json metrics;  // null when none stored
  std::int64_t event_count = 0;
  nlohmann::json manifest;  // null for runs stored before schema version 2
};

struct RunQuery {
  std::vector<std::string> statuses;          // any of; empty = all
  std::optional<std::string> controller;      // exact
  std::optional<std::string> preset;          // exact
  std::optional<std::string> name_contains;   // case-insensitive (ASCII) substring
  int limit = 50;
  int offset = 0;
};

struct RunPage {
  std::vector<RunRecord> runs;  // newest first
  std::int64_t total = 0;       // matching runs, ignoring limit/offset
};

struct EventRecord {
  std::int64_t id = 0;
  double t = 0;
  std::string kind;
  nlohmann::json data;
};

struct SeriesQuery {
  std::vector<std::string> channels;  // empty = all; "t" is always returned first
  std::optional<double> t_from;       // inclusive window on t
  std::optional<double> t_to;
  // Downsampling when more samples fall in the window: min/max per bucket. The window is cut
  // into max_points/2 buckets of consecutive samples; each bucket yields two rows, at the times
  // of its first and last sample, holding for every channel its minimum and maximum within the
  // bucket in the order they occur. Peaks survive (a stride would skip them), the envelope is
  // exact, and at most max_points rows come back. Must be >= 2.
  std::optional<std::size_t> max_points;
};

struct Series {
  std::vector<std::string> channels;         // "t" first
  std::vector<std::vector<double>> columns;  // one per channel, equal lengths
  std::int64_t total_samples = 0;            // stored for the run
  std::size_t window_samples = 0;            // inside [t_from, t_to] before downsampling
  bool downsampled = false;
};

// A series located but not yet read, so that it can be read a few chunks at a time
// (server/api/series_stream.h streams it): PlanSeries reads only t's chunk index (and the t values of
// the window's boundary chunks), ReadSeriesChunks then reads one channel of some chunks, each
// call in its own short read, so that a slow client never holds a snapshot open.
struct SeriesChunkSpan {
  std::int64_t chunk = 0;
  std::size_t skip = 0;  // samples of the chunk before the window
  std::size_t take = 0;  // samples of the chunk inside it (> 0)
};
struct SeriesPlan {
  std::vector<std::string> channels;  // as Series::channels: "t" first
  std::vector<int> channel_indices;   // their positions in the run's channel layout
  std::int64_t total_samples = 0;     // stored for the run
  std::size_t window_samples = 0;     // the takes added up
  std::vector<SeriesChunkSpan> chunks;  // in chunk order
};

// The columns of consecutive samples of one run, ready to store as one chunk (or to extend the
// run's newest partial chunk). columns[c][i] is channel c of sample first_seq + i.
struct ChunkData {
  std::int64_t chunk_index = 0;
  std::int64_t first_seq = 0;
  std::span<const std::vector<double>> columns;
  // The chunk is stored already (a partial chunk that grew): its rows are updated in place.
  // Otherwise they are inserted with a plain INSERT, which (unlike INSERT OR REPLACE, a delete
  // and an insert that SQLite must be able to undo alone) needs no statement journal: that
  // journal copied every page the insert touched once more.
  bool stored_before = false;
};

class Store;

// One BEGIN IMMEDIATE transaction on the write connection, holding its lock. Obtained from
// Store::BeginWrite; nothing is visible to readers until Commit.
class StoreWriteTransaction {
 public:
  StoreWriteTransaction(StoreWriteTransaction&&) = delete;
  ~StoreWriteTransaction();

  // `units`: one per channel (sim/sink.h's ChannelLayout::units), or empty.
  void MarkRunning(std::int64_t run_id, const std::vector<std::string>& channels, std::int64_t started_at_ms,
                   const std::vector<std::string>& units = {});
  // Inserts or replaces one chunk; a partial chunk is rewritten as it grows.
  void PutChunk(std::int64_t run_id, const ChunkData& chunk);
  void SetSampleCount(std::int64_t run_id, std::int64_t sample_count, std::int64_t samples_dropped);
  void AddEvent(std::int64_t run_id, double t, std::string_view kind, const nlohmann::json& data);
  void Finish(std::int64_t run_id, std::string_view status, std::string_view message, double end_time,
              std::optional<std::int64_t> steps, std::optional<double> wall_seconds, const nlohmann::json& metrics,
              std::int64_t ended_at_ms);
  // A storage-full failure marks the store (Store::MarkCannotWrite) before it is rethrown.
  void Commit();

 private:
  friend class Store;
  explicit StoreWriteTransaction(Store& store);
  Store& store_;
  Statement& Cached(std::optional<Statement>& slot, std::string_view sql);

  std::unique_lock<std::mutex> lock_;
  Database& db_;
  WriteTransaction transaction_;
  std::optional<Statement> insert_chunk_, replace_chunk_, update_chunk_, add_event_, set_count_;
};

class Store {
 public:
  // Opens or creates the database, migrates it to kStoreSchemaVersion, and marks runs left
  // queued or running by a previous server as interrupted (their samples stay).
  explicit Store(const std::string& path);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const std::string& path() const { return path_; }
  // Runs marked interrupted when this store opened.
  int recovered_interrupted() const { return recovered_interrupted_; }

  // `manifest`: the run's reproducibility manifest (server/storage/manifest.h); null = none.
  std::int64_t CreateRun(const NewRun& run, const nlohmann::json& manifest = nullptr);
  std::unique_ptr<StoreWriteTransaction> BeginWrite();

  RunPage ListRuns(const RunQuery& query);
  std::optional<RunRecord> GetRun(std::int64_t id);
  // nullopt when the run does not exist; UnknownChannelError for a channel it did not record.
  std::optional<Series> GetSeries(std::int64_t run_id, const SeriesQuery& query);
  std::vector<EventRecord> ListEvents(std::int64_t run_id, std::optional<std::string> kind, int limit, int offset);
  // The window of GetSeries(run_id, query) without its samples (query.max_points is not looked
  // at): nullopt when the run does not exist; UnknownChannelError as GetSeries.
  std::optional<SeriesPlan> PlanSeries(std::int64_t run_id, const SeriesQuery& query);
  // Appends the values of the layout channel `channel_index` over `spans` (consecutive entries
  // of one plan's chunks) to `out`. StoreError when a planned chunk is gone (the run deleted).
  void ReadSeriesChunks(std::int64_t run_id, int channel_index, std::span<const SeriesChunkSpan> spans,
                        std::vector<double>& out);

  enum class DeleteResult { kDeleted, kNotFound, kActive };
  // Deletes the run with its samples, metrics and events. A queued or running run is refused
  // (kActive): its writer would go on inserting rows for it.
  DeleteResult DeleteRun(std::int64_t id);

  // Runs `work` on the write connection inside one BEGIN IMMEDIATE transaction, committed when
  // it returns (rolled back when it throws). For the tables of the research loop
  // (server/research_store.*), which keep their SQL next to their logic.
  void Write(const std::function<void(Database&)>& work);
  // Runs `work` on a read connection inside one read snapshot.
  void Read(const std::function<void(Database&)>& work);

  // --- the write state (see the header comment) ---
  // 0 = no cap.
  void SetMaxBytes(std::int64_t max_bytes);
  std::int64_t max_bytes() const { return max_bytes_.load(); }
  // Pages in use ((page_count - freelist_count) * page_size) plus the WAL file; measured now on
  // the write connection, and the size cap state updated.
  std::int64_t MeasureSize();
  // The last size measured (cheap: for /api/health).
  std::int64_t last_size() const { return last_size_.load(); }
  // A write failed with a storage-full error: refuse new work until a probe succeeds.
  void MarkCannotWrite(const std::string& reason);
  // Why new work is refused now (cannot write, or at the size cap), or nullopt when it is not.
  // With `probe`, a refused store is probed first (at most every kProbeInterval).
  std::optional<std::string> WriteRefusal(bool probe = true);
  // True while a write failed for lack of space and no probe has succeeded since.
  bool cannot_write() const { return cannot_write_.load(); }
  // "ok", "storage_full" (cannot write) or "over_size_cap".
  std::string write_state() const;
  // Probes a store that cannot write now (ignoring kProbeInterval); true when it can again.
  bool ProbeWritable();

  // "ok", or SQLite's list of problems (PRAGMA integrity_check and foreign_key_check).
  std::string IntegrityCheck();
  int schema_version();

 private:
  friend class StoreWriteTransaction;
  class ReadLease;
  ReadLease AcquireReader();
  void ConfigureConnection(Database& db);
  int MarkInterrupted();
  // Runs `write` (a write on the write connection); a storage-full error marks the store.
  template <typename Operation>
  auto Guarded(Operation&& write) -> decltype(write());
  bool ProbeNow();

  std::string path_;
  std::atomic<std::int64_t> max_bytes_{0};
  std::atomic<std::int64_t> last_size_{0};
  std::atomic<bool> cannot_write_{false};
  std::atomic<bool> over_cap_{false};
  mutable std::mutex state_mutex_;  // guards the two below
  std::string cannot_write_reason_;
  std::chrono::steady_clock::time_point last_probe_{};
  std::mutex write_mutex_;
  std::unique_ptr<Database> writer_;
  std::mutex readers_mutex_;
  std::vector<std::unique_ptr<Database>> idle_readers_;
  int recovered_interrupted_ = 0;
};

// One row of a SELECT starting with RunSummaryColumns(), as a RunRecord (summary fields only).
RunRecord ReadRunSummary(const Statement& row);
std::string_view RunSummaryColumns();  // column names of the runs table, comma-separated

// Unix time now, in milliseconds.
std::int64_t UnixMillisNow();

}  // namespace wmrlab
