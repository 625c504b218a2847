#include "server/storage/research_store.h"

#include "server/storage/stored_json.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// The columns batches and tunings share, in the order ReadSummary reads them.
constexpr const char* kSummaryColumns = "id, name, spec, status, message, created_at, ended_at";

// A batch's or a tuning's row (selected with kSummaryColumns first).
template <typename Record>
Record ReadSummary(const Statement& select) {
  Record record;
  record.id = select.Integer(0);
  record.name = select.Text(1);
  record.spec = ParseStored(select.OptionalText(2));
  record.status = select.Text(3);
  record.message = select.Text(4);
  record.created_at_ms = select.Integer(5);
  record.ended_at_ms = select.OptionalInteger(6);
  return record;
}

}  // namespace

void ResearchStore::SetGolden(const std::string& preset, std::int64_t run_id) {
  store_.Write([&](Database& db) {
    Statement put(db, "INSERT OR REPLACE INTO golden_runs (preset, run_id, set_at) VALUES (?1, ?2, ?3)");
    put.Bind(1, std::string_view(preset)).Bind(2, run_id).Bind(3, UnixMillisNow()).Run();
  });
}

std::optional<GoldenRecord> ResearchStore::Golden(const std::string& preset) {
  std::optional<GoldenRecord> found;
  store_.Read([&](Database& db) {
    Statement select(db, "SELECT preset, run_id, set_at FROM golden_runs WHERE preset = ?1");
    select.Bind(1, std::string_view(preset));
    if (select.Step()) found = GoldenRecord{select.Text(0), select.Integer(1), select.Integer(2)};
  });
  return found;
}

bool ResearchStore::ClearGolden(const std::string& preset) {
  bool removed = false;
  store_.Write([&](Database& db) {
    Statement remove(db, "DELETE FROM golden_runs WHERE preset = ?1");
    remove.Bind(1, std::string_view(preset)).Run();
    removed = db.Changes() > 0;
  });
  return removed;
}

std::vector<GoldenRecord> ResearchStore::ListGolden() {
  std::vector<GoldenRecord> list;
  store_.Read([&](Database& db) {
    Statement select(db, "SELECT preset, run_id, set_at FROM golden_runs ORDER BY preset");
    while (select.Step()) list.push_back({select.Text(0), select.Integer(1), select.Integer(2)});
  });
  return list;
}

std::int64_t ResearchStore::CreateBatch(const std::string& name, const json& spec, const json& plan) {
  std::int64_t id = 0;
  store_.Write([&](Database& db) {
    Statement insert(db, "INSERT INTO batches (name, spec, plan, status, created_at) VALUES (?1, ?2, ?3, 'running', ?4)");
    insert.Bind(1, std::string_view(name))
        .Bind(2, std::string_view(DumpForStorage(spec)))
        .Bind(3, std::string_view(DumpForStorage(plan)))
        .Bind(4, UnixMillisNow())
        .Run();
    id = db.LastInsertRowId();
  });
  return id;
}

void ResearchStore::AddBatchMember(std::int64_t batch_id, std::int64_t index, std::int64_t run_id) {
  store_.Write([&](Database& db) {
    Statement insert(db, "INSERT OR REPLACE INTO batch_members (batch_id, member_index, run_id) VALUES (?1, ?2, ?3)");
    insert.Bind(1, batch_id).Bind(2, index).Bind(3, run_id).Run();
  });
}

void ResearchStore::EndBatch(std::int64_t id, const std::string& status, const std::string& message) {
  store_.Write([&](Database& db) {
    Statement update(db, "UPDATE batches SET status = ?2, message = ?3, ended_at = ?4 WHERE id = ?1");
    update.Bind(1, id).Bind(2, std::string_view(status)).Bind(3, std::string_view(message)).Bind(4, UnixMillisNow()).Run();
  });
}

std::optional<BatchRecord> ResearchStore::GetBatch(std::int64_t id, bool with_plan) {
  std::optional<BatchRecord> found;
  store_.Read([&](Database& db) {
    Statement select(db, std::string("SELECT ") + kSummaryColumns + ", plan FROM batches WHERE id = ?1");
    select.Bind(1, id);
    if (!select.Step()) return;
    BatchRecord batch = ReadSummary<BatchRecord>(select);
    if (with_plan) batch.plan = ParseStored(select.OptionalText(7));
    Statement members(db, R"sql(
      SELECT m.member_index, m.run_id, r.status, r.wall_seconds
      FROM batch_members m LEFT JOIN runs r ON r.id = m.run_id
      WHERE m.batch_id = ?1 ORDER BY m.member_index)sql");
    members.Bind(1, id);
    while (members.Step()) {
      BatchMemberRecord member;
      member.index = members.Integer(0);
      member.run_id = members.OptionalInteger(1);
      member.run_status = members.OptionalText(2).value_or("");
      if (!members.IsNull(3)) member.wall_seconds = members.Real(3);
      batch.members.push_back(std::move(member));
    }
    found = std::move(batch);
  });
  return found;
}

std::vector<BatchRecord> ResearchStore::ListBatches(int limit, int offset) {
  std::vector<BatchRecord> list;
  store_.Read([&](Database& db) {
    Statement select(db, std::string("SELECT ") + kSummaryColumns + " FROM batches ORDER BY id DESC LIMIT ?1 OFFSET ?2");
    select.Bind(1, std::int64_t{limit}).Bind(2, std::int64_t{offset});
    while (select.Step()) list.push_back(ReadSummary<BatchRecord>(select));
  });
  return list;
}

std::int64_t ResearchStore::CreateTuning(const std::string& name, const json& spec) {
  std::int64_t id = 0;
  store_.Write([&](Database& db) {
    Statement insert(db, "INSERT INTO tunings (name, spec, status, created_at) VALUES (?1, ?2, 'running', ?3)");
    insert.Bind(1, std::string_view(name)).Bind(2, std::string_view(DumpForStorage(spec))).Bind(3, UnixMillisNow()).Run();
    id = db.LastInsertRowId();
  });
  return id;
}

void ResearchStore::AddTrial(std::int64_t tuning_id, const TrialRecord& trial) {
  store_.Write([&](Database& db) {
    Statement insert(db, "INSERT OR REPLACE INTO tuning_trials (tuning_id, trial_index, gains, objective, status, run_ids) "
                         "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
    insert.Bind(1, tuning_id).Bind(2, trial.index).Bind(3, std::string_view(DumpForStorage(trial.gains)));
    if (trial.objective) insert.Bind(4, *trial.objective);
    else insert.BindNull(4);
    insert.Bind(5, std::string_view(trial.status)).Bind(6, std::string_view(DumpForStorage(json(trial.run_ids)))).Run();
  });
}

void ResearchStore::EndTuning(std::int64_t id, const std::string& status, const std::string& message) {
  store_.Write([&](Database& db) {
    Statement update(db, "UPDATE tunings SET status = ?2, message = ?3, ended_at = ?4 WHERE id = ?1");
    update.Bind(1, id).Bind(2, std::string_view(status)).Bind(3, std::string_view(message)).Bind(4, UnixMillisNow()).Run();
  });
}

std::optional<TuningRecord> ResearchStore::GetTuning(std::int64_t id) {
  std::optional<TuningRecord> found;
  store_.Read([&](Database& db) {
    Statement select(db, std::string("SELECT ") + kSummaryColumns + " FROM tunings WHERE id = ?1");
    select.Bind(1, id);
    if (!select.Step()) return;
    TuningRecord tuning = ReadSummary<TuningRecord>(select);
    Statement trials(db, "SELECT trial_index, gains, objective, status, run_ids FROM tuning_trials "
                         "WHERE tuning_id = ?1 ORDER BY trial_index");
    trials.Bind(1, id);
    while (trials.Step()) {
      TrialRecord trial;
      trial.index = trials.Integer(0);
      trial.gains = ParseStored(trials.OptionalText(1));
      if (!trials.IsNull(2)) trial.objective = trials.Real(2);
      trial.status = trials.Text(3);
      const json ids = ParseStored(trials.OptionalText(4));
      if (ids.is_array())
        for (const json& run : ids)
          if (run.is_number_integer()) trial.run_ids.push_back(run.get<std::int64_t>());
      tuning.trials.push_back(std::move(trial));
    }
    found = std::move(tuning);
  });
  return found;
}

std::vector<TuningRecord> ResearchStore::ListTunings(int limit, int offset) {
  std::vector<TuningRecord> list;
  store_.Read([&](Database& db) {
    Statement select(db, std::string("SELECT ") + kSummaryColumns + " FROM tunings ORDER BY id DESC LIMIT ?1 OFFSET ?2");
    select.Bind(1, std::int64_t{limit}).Bind(2, std::int64_t{offset});
    while (select.Step()) list.push_back(ReadSummary<TuningRecord>(select));
  });
  return list;
}

bool ResearchStore::AddPromotedPreset(const std::string& name, const json& scenario, std::int64_t source_run) {
  bool added = false;
  store_.Write([&](Database& db) {
    Statement insert(db, "INSERT OR IGNORE INTO promoted_presets (name, scenario, source_run, created_at) "
                         "VALUES (?1, ?2, ?3, ?4)");
    insert.Bind(1, std::string_view(name))
        .Bind(2, std::string_view(DumpForStorage(scenario)))
        .Bind(3, source_run)
        .Bind(4, UnixMillisNow())
        .Run();
    added = db.Changes() > 0;
  });
  return added;
}

std::optional<json> ResearchStore::PromotedPreset(const std::string& name) {
  std::optional<json> found;
  store_.Read([&](Database& db) {
    Statement select(db, "SELECT scenario FROM promoted_presets WHERE name = ?1");
    select.Bind(1, std::string_view(name));
    if (select.Step()) found = ParseStored(select.OptionalText(0));
  });
  return found;
}

std::vector<std::string> ResearchStore::PromotedPresetNames() {
  std::vector<std::string> names;
  store_.Read([&](Database& db) {
    Statement select(db, "SELECT name FROM promoted_presets ORDER BY name");
    while (select.Step()) names.push_back(select.Text(0));
  });
  return names;
}

}  // namespace wmrlab
