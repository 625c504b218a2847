#include "server/storage/store_schema.h"

#include <functional>
#include <string>
#include <vector>

#include "server/storage/store.h"

namespace wmrlab {
namespace {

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
      // 3 -> 4: run labels (issue 12 "Runs"; server/storage/run_metadata.h): a note per run and
      // its tags, one row each, indexed by tag so that `tag = thesis` over 10,000 runs is a
      // lookup, not a scan.
      [](Database& db) {
        db.Execute(R"sql(
          ALTER TABLE runs ADD COLUMN note TEXT NOT NULL DEFAULT '';
          CREATE TABLE run_tags (
            run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
            tag    TEXT NOT NULL,
            PRIMARY KEY (run_id, tag)
          );
          CREATE INDEX run_tags_by_tag ON run_tags(tag, run_id);
          CREATE INDEX runs_by_created ON runs(created_at);
        )sql");
      },
      // 4 -> 5: studies (issue 16; server/research/study_store.h): a paper's claim run as batches,
      // with its verdicts and report files.
      [](Database& db) {
        db.Execute(R"sql(
          CREATE TABLE studies (
            id         INTEGER PRIMARY KEY AUTOINCREMENT,
            name       TEXT NOT NULL,                           -- the study file's stem
            reduced    INTEGER NOT NULL DEFAULT 0,              -- 1: CI's reduced version
            status     TEXT NOT NULL,                           -- running, finished, cancelled, failed, interrupted
            message    TEXT NOT NULL DEFAULT '',
            created_at INTEGER NOT NULL,                        -- Unix ms
            ended_at   INTEGER,
            batch_ids  TEXT NOT NULL DEFAULT '[]',              -- JSON array, one batch per runs group
            verdict    TEXT,                                    -- reproduced, not_reproduced, unverifiable
            report     TEXT,                                    -- report.json
            files      TEXT                                     -- JSON object: file name -> text (report.md, *.svg)
          );
          CREATE INDEX studies_by_name ON studies(name, id);
        )sql");
      },
  };
  return migrations;
}

}  // namespace

void MigrateStoreSchema(Database& db) {
  const auto& migrations = Migrations();
  static_assert(kStoreSchemaVersion == 5, "add a migration when the schema version changes");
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

}  // namespace wmrlab
