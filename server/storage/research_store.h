#pragma once
// The research loop's tables (schema version 2, server/storage/store.cc): golden runs per preset,
// batches with their members, tunings with their trials, presets promoted from runs. The SQL
// lives here, beside the logic that uses it; the runs themselves stay in Store.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/storage/store.h"

namespace wmrlab {

struct GoldenRecord {
  std::string preset;
  std::int64_t run_id = 0;
  std::int64_t set_at_ms = 0;
};

struct BatchMemberRecord {
  std::int64_t index = 0;
  std::optional<std::int64_t> run_id;  // null until created (or when the run was deleted)
  std::string run_status;              // the run's status; "" without a run
  std::optional<double> wall_seconds;
};

struct BatchRecord {
  std::int64_t id = 0;
  std::string name;
  nlohmann::json spec;
  nlohmann::json plan;  // array of BatchMember::ToJson
  std::string status;
  std::string message;
  std::int64_t created_at_ms = 0;
  std::optional<std::int64_t> ended_at_ms;
  std::vector<BatchMemberRecord> members;  // those with a row, by index
};

struct TrialRecord {
  std::int64_t index = 0;
  nlohmann::json gains;  // pointer -> value
  std::optional<double> objective;
  std::string status;
  std::vector<std::int64_t> run_ids;
};

struct TuningRecord {
  std::int64_t id = 0;
  std::string name;
  nlohmann::json spec;
  std::string status;
  std::string message;
  std::int64_t created_at_ms = 0;
  std::optional<std::int64_t> ended_at_ms;
  std::vector<TrialRecord> trials;  // by index
};

class ResearchStore {
 public:
  explicit ResearchStore(Store& store) : store_(store) {}
  Store& runs() { return store_; }

  void SetGolden(const std::string& preset, std::int64_t run_id);
  std::optional<GoldenRecord> Golden(const std::string& preset);
  bool ClearGolden(const std::string& preset);
  std::vector<GoldenRecord> ListGolden();

  std::int64_t CreateBatch(const std::string& name, const nlohmann::json& spec, const nlohmann::json& plan);
  void AddBatchMember(std::int64_t batch_id, std::int64_t index, std::int64_t run_id);
  void EndBatch(std::int64_t id, const std::string& status, const std::string& message);
  std::optional<BatchRecord> GetBatch(std::int64_t id, bool with_plan = true);
  std::vector<BatchRecord> ListBatches(int limit, int offset);  // newest first, without members or plan

  std::int64_t CreateTuning(const std::string& name, const nlohmann::json& spec);
  void AddTrial(std::int64_t tuning_id, const TrialRecord& trial);
  void EndTuning(std::int64_t id, const std::string& status, const std::string& message);
  std::optional<TuningRecord> GetTuning(std::int64_t id);
  std::vector<TuningRecord> ListTunings(int limit, int offset);  // without trials

  // False when a promoted preset of that name exists.
  bool AddPromotedPreset(const std::string& name, const nlohmann::json& scenario, std::int64_t source_run);
  std::optional<nlohmann::json> PromotedPreset(const std::string& name);
  std::vector<std::string> PromotedPresetNames();

 private:
  Store& store_;
};

}  // namespace wmrlab
