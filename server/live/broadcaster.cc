#include "server/live/broadcaster.h"

#include <algorithm>
#include <cmath>

#include "server/common/json_response.h"
#include "sim/channel_meanings.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

RunBroadcaster::Clock::duration PeriodOf(double rate_hz) {
  const double rate = std::clamp(std::isfinite(rate_hz) ? rate_hz : kDefaultViewerRate, kMinViewerRate, kMaxViewerRate);
  return std::chrono::duration_cast<RunBroadcaster::Clock::duration>(std::chrono::duration<double>(1.0 / rate));
}

void AppendNumber(std::string& out, double value) {
  const double one[1] = {value};
  std::string array;
  AppendJsonNumbers(array, one);
  out.append(array, 1, array.size() - 2);  // strip [ ]
}

}  // namespace

RunBroadcaster::RunBroadcaster(std::int64_t run_id) : run_id_(run_id) {}

void RunBroadcaster::OnStart(const ChannelLayout& layout) {
  std::lock_guard<std::mutex> lock(mutex_);
  layout_ = layout;
  history_.assign(kHistoryRows * layout_.names.size(), 0.0);
  history_rows_ = 0;
  history_stride_ = 1;
  started_ = true;
  scratch_.reserve(256 + 24 * layout_.names.size());
  for (Viewer& viewer : viewers_) Greet(viewer);
}

void RunBroadcaster::Greet(Viewer& viewer) {
  if (viewer.greeted) return;
  // The run JSON the viewer joined with carries the scenario, whose solver names the codes.
  json meta = ChannelMetaJson(layout_.names, layout_.units,
                              viewer.run.is_object() ? viewer.run.value("scenario", json()) : json());
  json hello = {{"type", "hello"}, {"run", std::move(viewer.run)}, {"channels", layout_.names},
                {"channel_units", layout_.units},
                {"channel_meta", std::move(meta)},
                {"history", HistoryJson()}, {"live", !finished_}};
  viewer.handle.send(std::make_shared<const std::string>(SafeDump(hello)));
  viewer.greeted = true;
  viewer.run = nullptr;
}

void RunBroadcaster::AppendHistory(const Sample& sample) {
  const std::size_t width = layout_.names.size();
  if (width == 0 || sample.values.size() != width) return;
  if (history_rows_ == kHistoryRows) {
    // Keep every other row: the stride doubles and the buffer is half full again.
    for (std::size_t row = 1; row < kHistoryRows / 2; ++row)  // row 0 stays where it is
      std::copy_n(history_.begin() + static_cast<std::ptrdiff_t>(2 * row * width), width,
                  history_.begin() + static_cast<std::ptrdiff_t>(row * width));
    history_rows_ = kHistoryRows / 2;
    history_stride_ *= 2;
    if (sample.seq % history_stride_ != 0) return;
  }
  std::copy(sample.values.begin(), sample.values.end(),
            history_.begin() + static_cast<std::ptrdiff_t>(history_rows_ * width));
  ++history_rows_;
}

void RunBroadcaster::OnSample(const Sample& sample) {
  if (sample.seq % history_stride_ == 0) {
    std::lock_guard<std::mutex> lock(mutex_);
    AppendHistory(sample);
  }
  last_sample_t_.store(sample.t, std::memory_order_relaxed);
  if (viewer_count_.load(std::memory_order_relaxed) == 0) return;
  const Clock::time_point now = Clock::now();
  if (now.time_since_epoch().count() < next_publish_.load(std::memory_order_relaxed)) return;

  // Serialised once for every viewer; see the header for the open "dropped" ending.
  scratch_.assign("{\"type\":\"sample\",\"seq\":");
  scratch_ += std::to_string(sample.seq);
  scratch_ += ",\"t\":";
  AppendNumber(scratch_, sample.t);
  scratch_ += ",\"values\":";
  AppendJsonNumbers(scratch_, sample.values);
  if (!sample.predicted_poses.empty()) {
    scratch_ += ",\"horizon\":[";
    for (std::size_t i = 0; i < sample.predicted_poses.size(); ++i) {
      if (i) scratch_ += ',';
      const Eigen::Vector3d& pose = sample.predicted_poses[i];
      const double xyz[3] = {pose.x(), pose.y(), pose.z()};
      AppendJsonNumbers(scratch_, xyz);
    }
    scratch_ += ']';
  }
  scratch_ += ",\"dropped\":";
  Frame frame = std::make_shared<const std::string>(scratch_);

  std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.frames_serialised;
  for (Viewer& viewer : viewers_) {
    if (!viewer.schedule.Due(now)) continue;
    viewer.handle.send(frame);
    ++stats_.frames_sent;
  }
  RecomputeNextPublish();
}

void RunBroadcaster::SendToAll(const Frame& frame) {
  for (Viewer& viewer : viewers_) {
    Greet(viewer);  // a run that ends before it started (stopped while queued)
    viewer.handle.send(frame);
    ++stats_.frames_sent;
  }
}

void RunBroadcaster::OnEvent(const RunEvent& event) {
  const Frame frame = std::make_shared<const std::string>(
      SafeDump(json{{"type", "event"}, {"t", event.t}, {"kind", event.kind}, {"data", event.data}}));
  std::lock_guard<std::mutex> lock(mutex_);
  SendToAll(frame);
}

void RunBroadcaster::OnFinish(const RunOutcome& outcome) {
  const Frame frame = std::make_shared<const std::string>(SafeDump(json{{"type", "status"},
                                                                         {"status", ToString(outcome.status)},
                                                                         {"message", outcome.message},
                                                                         {"end_time", outcome.end_time},
                                                                         {"metrics", outcome.metrics}}));
  std::vector<Viewer> leaving;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    finished_ = true;
    final_frame_ = frame;
    SendToAll(frame);
    leaving.swap(viewers_);
    viewer_count_.store(0, std::memory_order_relaxed);
  }
  for (Viewer& viewer : leaving) viewer.handle.close();
}

json RunBroadcaster::HistoryJson() const {
  json values = json::object();
  const std::size_t width = layout_.names.size();
  for (std::size_t c = 0; c < width; ++c) {
    json column = json::array();
    for (std::size_t row = 0; row < history_rows_; ++row) column.push_back(history_[row * width + c]);
    values[layout_.names[c]] = std::move(column);
  }
  return {{"downsampled", history_stride_ > 1}, {"stride", history_stride_}, {"values", std::move(values)}};
}

bool RunBroadcaster::Join(ViewerHandle handle, double rate_hz, const json& run, std::size_t max_viewers) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!finished_ && viewers_.size() >= max_viewers) return false;
  Viewer viewer{std::move(handle), PublishSchedule(PeriodOf(rate_hz), Clock::now()), run, false};
  if (started_ || finished_) Greet(viewer);
  if (finished_) {
    viewer.handle.send(final_frame_);
    lock.unlock();
    viewer.handle.close();
    return true;
  }
  viewers_.push_back(std::move(viewer));
  viewer_count_.store(viewers_.size(), std::memory_order_relaxed);
  RecomputeNextPublish();
  return true;
}

void RunBroadcaster::Leave(const void* key) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::erase_if(viewers_, [key](const Viewer& viewer) { return viewer.handle.key == key; });
  viewer_count_.store(viewers_.size(), std::memory_order_relaxed);
  RecomputeNextPublish();
}

bool RunBroadcaster::SetRate(const void* key, double rate_hz) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (Viewer& viewer : viewers_) {
    if (viewer.handle.key != key) continue;
    viewer.schedule.Restart(PeriodOf(rate_hz), Clock::now());
    RecomputeNextPublish();
    return true;
  }
  return false;
}

bool RunBroadcaster::ServerStopping(const void* key) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = std::find_if(viewers_.begin(), viewers_.end(), [key](const Viewer& viewer) { return viewer.handle.key == key; });
  if (it == viewers_.end()) return false;
  const double reached = last_sample_t_.load(std::memory_order_relaxed);
  Greet(*it);
  it->handle.send(std::make_shared<const std::string>(
      SafeDump(json{{"type", "status"},
                    {"status", ToString(RunStatus::kInterrupted)},
                    {"message", "the server is stopping; the run is recorded as interrupted (its metrics are in the "
                                "stored run)"},
                    {"end_time", std::isnan(reached) ? json(nullptr) : json(reached)},
                    {"metrics", json::object()}})));
  ++stats_.frames_sent;
  viewers_.erase(it);
  viewer_count_.store(viewers_.size(), std::memory_order_relaxed);
  RecomputeNextPublish();
  return true;
}

void RunBroadcaster::RecomputeNextPublish() {
  Clock::time_point earliest = Clock::time_point::max();
  for (const Viewer& viewer : viewers_) earliest = std::min(earliest, viewer.schedule.earliest());
  next_publish_.store(earliest.time_since_epoch().count(), std::memory_order_relaxed);
}

bool RunBroadcaster::finished() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return finished_;
}

BroadcasterStats RunBroadcaster::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  BroadcasterStats stats = stats_;
  stats.viewers = viewers_.size();
  return stats;
}

}  // namespace wmrlab
