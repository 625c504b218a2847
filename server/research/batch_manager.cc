#include "server/research/batch_manager.h"

#include <algorithm>
#include <chrono>

#include "server/research/active_drives.h"

namespace wmrlab {
namespace {

// "k1 sweep #17 k1=2 seed=3": the batch's name and id, then each swept value under the last
// token of its pointer, so that twelve members are not twelve identical names (issue 12).
std::string MemberRunName(const std::string& batch_name, std::int64_t batch_id, const BatchMember& member) {
  std::string name = batch_name + " #" + std::to_string(batch_id);
  for (const auto& [pointer, value] : member.values.items()) {
    const std::size_t slash = pointer.rfind('/');
    std::string value_text = value.is_string() ? value.get<std::string>() : value.dump();
    if (value_text.size() > 24) value_text = value_text.substr(0, 21) + "...";
    name += " " + (slash == std::string::npos ? pointer : pointer.substr(slash + 1)) + "=" + value_text;
    if (name.size() > 180) break;
  }
  if (member.seed) name += " seed=" + std::to_string(*member.seed);
  return name.size() > 200 ? name.substr(0, 200) : name;
}

}  // namespace
using json = nlohmann::json;

BatchManager::BatchManager(ResearchStore& research, RunManager& runs, PresetLoader presets)
    : research_(research), runs_(runs), presets_(std::move(presets)) {
  runs_.AddFinishedListener([this](std::int64_t id, const std::string&) { OnRunFinished(id); });
  driver_ = std::thread([this] { DriverLoop(); });
}

BatchManager::~BatchManager() { Shutdown(); }

BatchManager::Started BatchManager::Start(const json& document) {
  ValidationIssues issues;
  BatchSpec spec = ParseBatchSpec(document, issues);
  issues.ThrowIfAny();
  auto base = ResolveBase(spec.base, "/base", presets_, issues);
  issues.ThrowIfAny();
  CheckPointersInBase(spec, base->scenario, issues);  // named at their place in the document
  issues.ThrowIfAny();
  auto batch = std::make_shared<ActiveBatch>();
  batch->members = ExpandBatch(spec);
  // Many more members in flight than workers would only lengthen the research queue: they cannot
  // run at once, and a second batch would wait behind all of them. One more per worker, queued,
  // keeps the workers busy while this driver prepares the next (see ActiveBatch::submit_ahead).
  const int workers = std::max(1, runs_.workers());
  batch->max_parallel = static_cast<std::size_t>(spec.max_parallel > 0 ? std::min(spec.max_parallel, workers) : workers);
  batch->submit_ahead = batch->max_parallel >= static_cast<std::size_t>(workers) ? batch->max_parallel : 0;
  // Every member prepared now: a typo in a pointer or a gain outside its range is a 400 before
  // the first run, not the 57th member failing an hour in. Identical problems of many members
  // are reported for the first few only. The first max_parallel members, submitted at once,
  // keep what was built for them; the later ones are built again when their turn comes
  // (holding every member's Simulation would make a 10,000-member batch hold 10,000).
  constexpr std::size_t kMaxReported = 20;
  for (std::size_t i = 0; i < batch->members.size() && issues.size() < kMaxReported; ++i) {
    const std::string at = "/members/" + std::to_string(i);
    try {
      auto prepared = PrepareScenario(MemberScenario(base->scenario, batch->members[i], i), at, issues);
      if (!prepared) continue;
      runs_.CheckBudget(*prepared, at);  // 400 over_budget per member
      if (i < batch->max_parallel) batch->prepared.emplace(i, std::move(*prepared));
    } catch (const ValidationError& e) {
      for (const auto& issue : e.issues()) issues.AddRendered(issue.pointer, issue.rule, issue.got);
    }
  }
  issues.ThrowIfAny();
  batch->base = std::move(base->scenario);
  batch->preset = base->preset;
  batch->slot = runs_.AdmitResearch("batch");  // QueueFullError: nothing stored
  json plan = json::array();
  for (const BatchMember& member : batch->members) plan.push_back(member.ToJson());
  batch->id = research_.CreateBatch(spec.name, document, plan);
  batch->name = spec.name;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) throw std::runtime_error("the server is stopping");
    active_[batch->id] = batch;
    fill_requests_.insert(batch->id);
  }
  changed_.notify_all();
  return {batch->id, batch->members.size()};
}

bool BatchManager::Cancel(std::int64_t id) {
  std::vector<std::int64_t> to_stop;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = active_.find(id);
    if (it == active_.end()) return false;
    it->second->cancelled = true;
    for (const auto& [run_id, index] : it->second->in_flight) to_stop.push_back(run_id);
    fill_requests_.insert(id);
  }
  // Stopped here, on the caller's thread, so the runs end within a step of the request.
  for (std::int64_t run_id : to_stop) runs_.Stop(run_id);
  changed_.notify_all();
  return true;
}

bool BatchManager::IsActive(std::int64_t id) const { return IsActiveIn(mutex_, active_, id); }

bool BatchManager::WaitUntilEnded(std::int64_t id, double timeout_seconds) const {
  return WaitUntilGone(mutex_, changed_, active_, id, timeout_seconds);
}

void BatchManager::OnRunFinished(std::int64_t run_id) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!run_to_batch_.count(run_id)) return;
    finished_runs_.push_back(run_id);
  }
  changed_.notify_all();
}

void BatchManager::DriverLoop() {
  for (;;) {
    std::vector<std::shared_ptr<ActiveBatch>> to_fill;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return stopping_ || !finished_runs_.empty() || !fill_requests_.empty(); });
      if (stopping_) return;
      for (std::int64_t run_id : finished_runs_) {
        auto batch_it = run_to_batch_.find(run_id);
        if (batch_it == run_to_batch_.end()) continue;
        auto active = active_.find(batch_it->second);
        if (active != active_.end()) {
          active->second->in_flight.erase(run_id);
          fill_requests_.insert(active->first);
        }
        run_to_batch_.erase(batch_it);
      }
      finished_runs_.clear();
      for (std::int64_t id : fill_requests_) {
        auto active = active_.find(id);
        if (active != active_.end()) to_fill.push_back(active->second);
      }
      fill_requests_.clear();
    }
    for (const auto& batch : to_fill) {
      Fill(*batch);
      FinishIfDone(*batch);
    }
  }
}

void BatchManager::Fill(ActiveBatch& batch) {
  for (;;) {
    std::size_t index = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_ || batch.cancelled || batch.next >= batch.members.size() ||
          // Ahead only while this batch drives alone: with several, each one's own members
          // already keep the workers busy, and submitting ahead for all would fill the run
          // queue (10 batches would queue 4 members each).
          batch.in_flight.size() >= batch.max_parallel + (active_.size() == 1 ? batch.submit_ahead : 0))
        return;
      index = batch.next++;
    }
    RunManager::SubmitOptions options;
    options.preset = batch.preset;
    options.origin = RunOrigin::kResearch;
    options.name = MemberRunName(batch.name, batch.id, batch.members[index]);
    options.tags = {"batch:" + std::to_string(batch.id)};
    std::int64_t run_id = 0;
    try {
      auto kept = batch.prepared.extract(index);
      PreparedRun prepared =
          kept ? std::move(kept.mapped()) : runs_.Prepare(MemberScenario(batch.base, batch.members[index], index));
      // Mapped under the lock: a short run can end (and its listener fire) before Submit
      // returns, and the driver must then find it. The listener only queues a note, so holding
      // the lock across Submit cannot deadlock.
      std::lock_guard<std::mutex> lock(mutex_);
      run_id = runs_.Submit(std::move(prepared), std::move(options)).id;
      batch.in_flight[run_id] = index;
      run_to_batch_[run_id] = batch.id;
    } catch (const std::exception&) {
      // Validated at Start, so this is the server stopping (or the store failing): the member
      // cannot run; the batch ends as interrupted once nothing is in flight.
      std::lock_guard<std::mutex> lock(mutex_);
      ++batch.failed_submissions;
      batch.cancelled = true;
      return;
    }
    research_.AddBatchMember(batch.id, static_cast<std::int64_t>(index), run_id);
  }
}

void BatchManager::FinishIfDone(ActiveBatch& batch) {
  std::string status, message;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!batch.in_flight.empty()) return;
    if (batch.next < batch.members.size() && !batch.cancelled) return;
    if (batch.failed_submissions > 0) {
      status = "interrupted";
      message = "a member could not be submitted (the server is stopping?)";
    } else if (batch.cancelled) {
      status = "cancelled";
      message = "cancelled after " + std::to_string(batch.next) + " of " + std::to_string(batch.members.size()) +
                " members started";
    } else {
      status = "finished";
    }
  }
  research_.EndBatch(batch.id, status, message);
  batch.slot.Release();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    active_.erase(batch.id);
  }
  changed_.notify_all();
  ended_listeners_.Notify(batch.id);
}

void BatchManager::Shutdown() {
  std::vector<std::int64_t> running;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && !driver_.joinable()) return;
    stopping_ = true;
    for (const auto& [id, batch] : active_) running.push_back(id);
  }
  changed_.notify_all();
  if (driver_.joinable()) driver_.join();
  for (std::int64_t id : running) {
    try {
      research_.EndBatch(id, "interrupted", "the server stopped while the batch ran");
    } catch (const std::exception&) {
      // The store is going away too; the next open marks the batch interrupted.
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    active_.clear();
  }
  changed_.notify_all();
  for (std::int64_t id : running) ended_listeners_.Notify(id);
}

json BatchJson(const BatchRecord& batch, bool members) {
  const std::size_t total = batch.plan.is_array() ? batch.plan.size() : 0;
  std::vector<const BatchMemberRecord*> by_index(total, nullptr);
  for (const BatchMemberRecord& member : batch.members)
    if (member.index >= 0 && static_cast<std::size_t>(member.index) < total)
      by_index[static_cast<std::size_t>(member.index)] = &member;
  const bool running = batch.status == "running";
  std::size_t done = 0, failed = 0, in_run = 0, queued = 0;
  std::map<std::string, std::size_t> statuses;
  json list = json::array();
  for (std::size_t i = 0; i < total; ++i) {
    const BatchMemberRecord* member = by_index[i];
    std::string status;
    if (member && member->run_id) status = member->run_status;
    else status = running ? "queued" : "cancelled";
    if (status == "finished") ++done;
    else if (status == "running") ++in_run;
    else if (status == "queued") ++queued;
    else ++failed;
    ++statuses[status];
    if (members) {
      const json& planned = batch.plan[i];
      list.push_back({{"index", i},
                      {"run_id", member && member->run_id ? json(*member->run_id) : json(nullptr)},
                      {"status", status},
                      {"values", planned.contains("values") ? planned["values"] : json::object()},
                      {"seed", planned.contains("seed") ? planned["seed"] : json(nullptr)},
                      {"wall_seconds", member && member->wall_seconds ? json(*member->wall_seconds) : json(nullptr)}});
    }
  }
  const std::size_t ended = done + failed;
  json eta = nullptr;
  if (running && ended > 0) {
    // Throughput so far (which includes the parallelism) times what is left.
    const double elapsed = static_cast<double>(UnixMillisNow() - batch.created_at_ms) / 1000.0;
    eta = elapsed / static_cast<double>(ended) * static_cast<double>(total - ended);
  } else if (!running) {
    eta = 0.0;
  }
  json counted = json::object();
  for (const auto& [status, count] : statuses) counted[status] = count;
  json out = DriveRecordJson(batch, "batch", batch.spec);
  out["progress"] = {{"total", total}, {"done", done}, {"failed", failed}, {"running", in_run}, {"queued", queued},
                     {"fraction", total ? static_cast<double>(ended) / static_cast<double>(total) : 1.0},
                     {"eta_seconds", eta}};
  out["statuses"] = std::move(counted);
  if (members) out["members"] = std::move(list);
  return out;
}

}  // namespace wmrlab
