#include "server/research/batch_shard.h"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <vector>

#include "server/common/version.h"
#include "server/research/batch_plan.h"
#include "server/storage/store_merge.h"
#include "server/storage/stored_json.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// The runs that ended, queued by the RunManager's listener (a worker thread) for the shard's
// loop. Shared, because the listener outlives RunBatchShard's frame.
struct EndedRuns {
  std::mutex mutex;
  std::condition_variable changed;
  std::map<std::int64_t, std::size_t> in_flight;  // run id -> member index
  std::deque<std::pair<std::int64_t, std::string>> ended;
};

std::int64_t ParseCount(std::string_view text, std::string_view what) {
  if (text.empty() || text.size() > 9 || text.find_first_not_of("0123456789") != std::string_view::npos)
    throw std::invalid_argument("--shard wants i/N with whole numbers, got " + std::string(what));
  return std::stoll(std::string(text));
}

// The shard file is new, or holds this very shard: refuses anything else, naming the difference.
std::int64_t OpenShardBatch(ResearchStore& research, const ShardSelection& shard, const json& document,
                            const BatchSpec& spec, const std::vector<BatchMember>& members) {
  Store& store = research.runs();
  const std::string key = BatchKey(DumpForStorage(document));
  if (auto identity = ReadShardIdentity(store)) {
    const std::string where = store.path() + " holds shard " + std::to_string(identity->index) + "/" +
                              std::to_string(identity->count);
    if (identity->batch_key != key) throw StoreError(where + " of another batch document; give this shard another --db");
    if (identity->index != shard.index || identity->count != shard.count)
      throw StoreError(where + ", not " + std::to_string(shard.index) + "/" + std::to_string(shard.count));
    if (identity->code_version != CodeVersion())
      throw StoreError(where + " run by code version " + identity->code_version + ", this is " + CodeVersion() +
                       "; its members would mix versions: start it in a new file");
    return identity->batch_id;
  }
  RunQuery any;
  any.limit = 1;
  if (store.ListRuns(any).total > 0)
    throw StoreError(store.path() + " already holds runs and is no shard; a shard needs a new --db file");
  json plan = json::array();
  for (const BatchMember& member : members) plan.push_back(member.ToJson());
  const std::int64_t batch_id = research.CreateBatch(spec.name, document, plan);
  WriteShardIdentity(store, {key, batch_id, shard.index, shard.count, static_cast<std::int64_t>(members.size()),
                             CodeVersion()});
  return batch_id;
}

}  // namespace

ShardSelection ParseShardSelection(std::string_view text) {
  const auto slash = text.find('/');
  if (slash == std::string_view::npos) throw std::invalid_argument("--shard wants i/N (e.g. 0/4), got " + std::string(text));
  ShardSelection shard;
  shard.index = ParseCount(text.substr(0, slash), text);
  shard.count = ParseCount(text.substr(slash + 1), text);
  if (shard.count < 1 || shard.count > kMaxShards)
    throw std::invalid_argument("--shard N must be from 1 to " + std::to_string(kMaxShards) + ", got " + std::string(text));
  if (shard.index >= shard.count)
    throw std::invalid_argument("--shard i must be from 0 to N-1, got " + std::string(text));
  return shard;
}

CheckedBatch CheckBatchDocument(const json& document, const PresetLoader& presets) {
  ValidationIssues issues;
  BatchSpec spec = ParseBatchSpec(document, issues);
  issues.ThrowIfAny();
  auto base = ResolveBase(spec.base, "/base", presets, issues);
  issues.ThrowIfAny();
  CheckPointersInBase(spec, base->scenario, issues);
  issues.ThrowIfAny();
  return {std::move(spec), std::move(*base)};
}

ShardOutcome RunBatchShard(const json& document, const ShardSelection& shard, ResearchStore& research, RunManager& runs,
                           const PresetLoader& presets, const std::function<void(const ShardProgress&)>& progress,
                           const std::atomic<bool>& cancel) {
  const CheckedBatch checked = CheckBatchDocument(document, presets);
  const BatchSpec& spec = checked.spec;
  const ResolvedBase* base = &checked.base;
  ValidationIssues issues;
  const std::vector<BatchMember> members = ExpandBatch(spec);
  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < members.size(); ++i)
    if (shard.Holds(i)) mine.push_back(i);
  // As BatchManager::Start: every member of the shard checked before the first one runs.
  constexpr std::size_t kMaxReported = 20;
  for (std::size_t i : mine) {
    if (issues.size() >= kMaxReported) break;
    const std::string at = "/members/" + std::to_string(i);
    try {
      if (auto prepared = PrepareScenario(MemberScenario(base->scenario, members[i], i), at, issues))
        runs.CheckBudget(*prepared, at);
    } catch (const ValidationError& e) {
      for (const auto& issue : e.issues()) issues.AddRendered(issue.pointer, issue.rule, issue.got);
    }
  }
  issues.ThrowIfAny();

  ShardOutcome outcome;
  outcome.batch_id = OpenShardBatch(research, shard, document, spec, members);
  outcome.progress.total = mine.size();
  std::map<std::size_t, bool> whole;  // member index -> stored whole
  if (auto stored = research.GetBatch(outcome.batch_id, false)) {
    for (const BatchMemberRecord& member : stored->members) {
      if (!member.run_id) continue;
      if (IsWholeRunStatus(member.run_status)) whole[static_cast<std::size_t>(member.index)] = true;
      else research.runs().DeleteRun(*member.run_id);  // half-way: its partial run goes, it runs again
    }
  }
  std::vector<std::size_t> members_to_run;
  for (std::size_t i : mine) {
    if (whole.count(i)) ++outcome.progress.skipped;
    else members_to_run.push_back(i);
  }
  if (progress) progress(outcome.progress);

  auto state = std::make_shared<EndedRuns>();
  runs.AddFinishedListener([state](std::int64_t id, const std::string& status) {
    std::lock_guard<std::mutex> lock(state->mutex);
    if (!state->in_flight.count(id)) return;
    state->ended.emplace_back(id, status);
    state->changed.notify_all();
  });
  RunManager::ResearchSlot slot = runs.AdmitResearch("batch shard");
  const std::size_t max_parallel = static_cast<std::size_t>(std::max(
      1, spec.max_parallel > 0 ? std::min(spec.max_parallel, runs.workers()) : runs.workers()));
  std::size_t next = 0;
  bool stop_sent = false;
  for (;;) {
    while (!cancel.load() && next < members_to_run.size()) {
      {
        std::lock_guard<std::mutex> lock(state->mutex);
        if (state->in_flight.size() >= max_parallel) break;
      }
      const std::size_t index = members_to_run[next++];
      RunManager::SubmitOptions options;
      options.preset = base->preset;
      options.origin = RunOrigin::kResearch;
      PreparedRun prepared = runs.Prepare(MemberScenario(base->scenario, members[index], index));
      std::int64_t run_id = 0;
      {
        // Mapped under the lock: a short run may end before Submit returns (as in BatchManager).
        std::lock_guard<std::mutex> lock(state->mutex);
        run_id = runs.Submit(std::move(prepared), std::move(options)).id;
        state->in_flight[run_id] = index;
      }
      research.AddBatchMember(outcome.batch_id, static_cast<std::int64_t>(index), run_id);
    }
    std::vector<std::pair<std::int64_t, std::string>> ended;
    std::vector<std::int64_t> to_stop;
    {
      std::unique_lock<std::mutex> lock(state->mutex);
      if (state->in_flight.empty() && (cancel.load() || next >= members_to_run.size())) break;
      state->changed.wait_for(lock, std::chrono::milliseconds(100), [&] { return !state->ended.empty(); });
      for (auto& item : state->ended) {
        state->in_flight.erase(item.first);
        ended.push_back(std::move(item));
      }
      state->ended.clear();
      outcome.progress.running = state->in_flight.size();
      if (cancel.load() && !stop_sent)
        for (const auto& [run_id, index] : state->in_flight) to_stop.push_back(run_id);
    }
    if (!to_stop.empty() || (cancel.load() && !stop_sent)) {
      for (std::int64_t run_id : to_stop) runs.Stop(run_id);
      stop_sent = true;
    }
    for (const auto& [run_id, status] : ended) {
      ++outcome.progress.ended;
      if (status != "finished") ++outcome.progress.not_finished;
    }
    if (!ended.empty() && progress) progress(outcome.progress);
  }
  slot.Release();
  outcome.cancelled = cancel.load() && outcome.progress.skipped + outcome.progress.ended < outcome.progress.total;
  const std::string label = "shard " + std::to_string(shard.index) + "/" + std::to_string(shard.count) + ": ";
  research.EndBatch(outcome.batch_id, outcome.cancelled ? "cancelled" : "finished",
                    label + std::to_string(outcome.progress.skipped + outcome.progress.ended) + " of " +
                        std::to_string(outcome.progress.total) + " members stored" +
                        (outcome.progress.skipped ? " (" + std::to_string(outcome.progress.skipped) + " from an earlier run)" : ""));
  return outcome;
}

}  // namespace wmrlab
