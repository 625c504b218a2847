#include "server/research/study_manager.h"

#include "server/research/batch_manager.h"
#include "server/research/slurm_batches.h"
#include "server/research/study_report.h"

namespace wmrlab {

using json = nlohmann::json;

StudyManager::StudyManager(ResearchStore& research, BatchManager& batches, SlurmBatches* slurm,
                           std::filesystem::path studies_directory)
    : research_(research), batches_(batches), slurm_(slurm), directory_(std::move(studies_directory)),
      studies_(research.runs()) {
  studies_.MarkInterrupted();
  driver_ = std::thread([this] { DriverLoop(); });
}

StudyManager::~StudyManager() { Shutdown(); }

StudyManager::Started StudyManager::Start(const std::string& name, bool reduced, const std::string& executor_name) {
  auto active = std::make_shared<Active>();
  active->study = LoadStudy(directory_, name, reduced);  // a bare name only: the handler checked it
  json extras = json::object();
  StudyExecutor& executor = active->executor;
  executor.name = executor_name;
  if (executor_name == "slurm") {
    if (!slurm_) throw std::invalid_argument("this server submits no batches to Slurm");
    extras = {{"executor", "slurm"}};
    executor.start = [this](const json& document) { return slurm_->Start(document).id; };
    executor.is_active = [this](std::int64_t id) { return slurm_->IsActive(id); };
    executor.cancel = [this](std::int64_t id) { slurm_->Cancel(id); };
  } else {
    executor.start = [this](const json& document) { return batches_.Start(document).id; };
    executor.is_active = [this](std::int64_t id) { return batches_.IsActive(id); };
    executor.cancel = [this](std::int64_t id) { batches_.Cancel(id); };
  }
  {
    std::lock_guard lock(mutex_);
    if (stopping_) throw StudiesBusyError("the server is stopping");
    if (active_.size() >= kMaxActiveStudies)
      throw StudiesBusyError(std::to_string(kMaxActiveStudies) + " studies are running; wait for one to end");
  }
  active->started_at_ms = UnixMillisNow();
  active->begin = std::chrono::steady_clock::now();
  active->batch_ids = StartStudyBatches(active->study, executor, extras);
  try {
    active->id = studies_.Create(active->study.name, reduced, active->batch_ids);
  } catch (...) {
    // A store that cannot write (SQLITE_FULL): no row, so no batch may go on unwatched.
    for (std::int64_t batch : active->batch_ids) executor.cancel(batch);
    throw;
  }
  Started started{active->id, active->batch_ids, 0};
  for (const auto& group : active->study.groups) started.total += group.members;
  {
    std::lock_guard lock(mutex_);
    active_[active->id] = active;
  }
  wake_.notify_all();
  return started;
}

bool StudyManager::IsActive(std::int64_t id) const {
  std::lock_guard lock(mutex_);
  return active_.count(id) > 0;
}

bool StudyManager::Cancel(std::int64_t id) {
  std::shared_ptr<Active> active;
  {
    std::lock_guard lock(mutex_);
    auto found = active_.find(id);
    if (found == active_.end()) return false;
    active = found->second;
    active->cancelled = true;
  }
  for (std::int64_t batch : active->batch_ids) active->executor.cancel(batch);
  wake_.notify_all();
  return true;
}

void StudyManager::DriverLoop() {
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    wake_.wait_for(lock, std::chrono::milliseconds(200));
    std::vector<std::shared_ptr<Active>> ended;
    for (const auto& [id, active] : active_) {
      bool running = false;
      for (std::int64_t batch : active->batch_ids) running = running || active->executor.is_active(batch);
      if (!running) ended.push_back(active);
    }
    lock.unlock();
    for (const auto& active : ended) {
      Finish(*active);
      std::lock_guard erase(mutex_);
      active_.erase(active->id);
    }
    lock.lock();
  }
}

void StudyManager::Finish(Active& active) {
  try {
    if (active.cancelled) {
      studies_.End(active.id, "cancelled", "cancelled before its batches ended", nullptr, {});
      return;
    }
    StudyTiming timing;
    timing.started_at_ms = active.started_at_ms;
    timing.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - active.begin).count();
    timing.executor = active.executor.name;
    const json report = BuildStudyReport(active.study, CollectStudyResults(active.study, research_, active.batch_ids),
                                         active.batch_ids, timing);
    studies_.End(active.id, "finished", report["matches_expected"].get<bool>() ? "" : "a verdict differs from the expected one",
                 report, StudyReportFiles(report));
  } catch (const std::exception& e) {
    // A full disk (or a vanished batch) ends the study failed, saying why; the server goes on.
    try {
      studies_.End(active.id, "failed", e.what(), nullptr, {});
    } catch (const std::exception&) {
    }
  }
}

std::optional<json> StudyManager::StudyJson(std::int64_t id) {
  const auto record = studies_.Get(id, false);
  if (!record) return std::nullopt;
  json out = {{"id", record->id}, {"name", record->name}, {"reduced", record->reduced}, {"status", record->status},
              {"message", record->message}, {"created_at_ms", record->created_at_ms},
              {"ended_at_ms", record->ended_at_ms ? json(*record->ended_at_ms) : json(nullptr)},
              {"batch_ids", record->batch_ids}, {"verdict", record->verdict.empty() ? json(nullptr) : json(record->verdict)}};
  out["progress"] = StudyProgress(research_, record->batch_ids);
  out["progress"].erase("batch_ids");
  if (record->report.is_object()) {
    out["report"] = record->report;
    json files = json::array();
    for (const auto& [name, text] : StudyReportFiles(record->report)) files.push_back(name);
    out["files"] = files;
  }
  return out;
}

json StudyManager::Catalog() {
  std::map<std::pair<std::string, bool>, StudyRecord> latest;
  for (auto& record : studies_.LatestEnded()) latest[{record.name, record.reduced}] = std::move(record);
  std::map<std::string, std::int64_t> running;
  for (const auto& record : studies_.List(50, 0))
    if (record.status == "running" && !running.count(record.name)) running[record.name] = record.id;
  json list = json::array();
  for (const auto& listing : ListStudies(directory_)) {
    json entry = {{"name", listing.name}};
    if (!listing.study) {
      entry["error"] = listing.error;
      list.push_back(std::move(entry));
      continue;
    }
    const Study& study = *listing.study;
    json verdicts = json::array();
    for (const auto& verdict : study.verdicts)
      verdicts.push_back({{"name", verdict.name}, {"rule", verdict.rule.value("rule", std::string())},
                          {"expected", verdict.expected}});
    std::size_t runs = 0;
    for (const auto& group : study.groups) runs += group.members;
    entry.update({{"paper", study.paper}, {"title", study.title}, {"claim", study.claim}, {"where", study.where},
                  {"preset_claim", study.preset_claim}, {"paper_values", study.paper_values},
                  {"assumptions", study.assumptions}, {"verdicts", verdicts}, {"runs", runs},
                  {"has_reduced", study.has_reduced},
                  {"running_id", running.count(study.name) ? json(running[study.name]) : json(nullptr)}});
    for (bool reduced : {false, true}) {
      auto found = latest.find({study.name, reduced});
      if (found == latest.end()) continue;
      const StudyRecord& record = found->second;
      json last = {{"id", record.id}, {"status", record.status}, {"verdict", record.verdict},
                   {"ended_at_ms", record.ended_at_ms ? json(*record.ended_at_ms) : json(nullptr)},
                   {"batch_ids", record.batch_ids}};
      const json& report = record.report;
      for (const char* key : {"date", "code_version", "matches_expected", "paper_values", "wall_seconds", "run_ids"})
        if (report.contains(key)) last[key] = report[key];
      json judged = json::array();
      for (const auto& verdict : report.value("verdicts", json::array()))
        judged.push_back({{"name", verdict.value("name", std::string())}, {"verdict", verdict.value("verdict", std::string())},
                          {"expected", verdict.value("expected", std::string())},
                          {"reason", verdict.value("reason", std::string())}});
      last["verdicts"] = judged;
      entry[reduced ? "last_reduced" : "last"] = last;
    }
    list.push_back(std::move(entry));
  }
  return {{"studies", list}, {"directory", directory_.string()}};
}

void StudyManager::Shutdown() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && !driver_.joinable()) return;
    stopping_ = true;
  }
  wake_.notify_all();
  if (driver_.joinable()) driver_.join();
  std::lock_guard lock(mutex_);
  for (const auto& [id, active] : active_) {
    try {
      studies_.End(id, "interrupted", "the server stopped before its batches ended", nullptr, {});
    } catch (const std::exception&) {
    }
  }
  active_.clear();
}

}  // namespace wmrlab
