#include "server/foxglove/foxglove_session.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <type_traits>
#include <variant>

#include "server/common/json_response.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

std::string RunPrefix(std::int64_t run_id) { return "/run/" + std::to_string(run_id); }

// A parameter the Parameters panel can show and edit: a number, a boolean or numbers.
bool IsParameterValue(const json& value) {
  if (value.is_number() || value.is_boolean()) return true;
  if (!value.is_array() || value.empty()) return false;
  for (const json& item : value)
    if (!item.is_number()) return false;
  return true;
}

json ParametersOf(const json& controller_params) {
  json parameters = json::object();
  if (!controller_params.is_object()) return parameters;
  for (const auto& [name, value] : controller_params.items())
    if (IsParameterValue(value)) parameters[name] = value;
  return parameters;
}

// A number of the broadcaster's frames: the non-finite ones are written as strings.
double NumberOf(const json& value) {
  if (value.is_number()) return value.get<double>();
  if (value.is_string()) {
    const std::string& text = value.get_ref<const std::string&>();
    if (text == "Infinity") return std::numeric_limits<double>::infinity();
    if (text == "-Infinity") return -std::numeric_limits<double>::infinity();
  }
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

FoxgloveSession::FoxgloveSession(FoxgloveSessionOptions options, FoxgloveSessionOutput output)
    : options_(std::move(options)), output_(std::move(output)) {}

void FoxgloveSession::Open() {
  json metadata = {{"version", options_.version},
                   {"topics", "/run/<id>/... per queued or running run"},
                   {"parameters", "/run/<id>/<controller parameter>"},
                   {"rate_hz", std::to_string(options_.rate_hz)}};
  output_.send_text(ServerInfoMessage({"parameters", "parametersSubscribe"}, metadata,
                                      std::to_string(reinterpret_cast<std::uintptr_t>(output_.viewer_key))));
  SyncRuns();
}

void FoxgloveSession::SyncRuns() {
  if (closed_) return;
  if (options_.runs)
    for (std::int64_t id : options_.runs->ActiveIds())
      if (!runs_.count(id) && !done_runs_.count(id)) Join(id);
  if (output_.frames_dropped) {
    const std::uint64_t dropped = output_.frames_dropped();
    const auto now = std::chrono::steady_clock::now();
    if (dropped > dropped_reported_ && now - last_drop_warning_ >= std::chrono::seconds(1)) {
      Status(FoxgloveStatusLevel::kWarning,
             std::to_string(dropped - dropped_reported_) + " frames dropped since the last warning (" +
                 std::to_string(dropped) + " in all): this client reads slower than the server sends; the oldest "
                 "waiting frames are dropped");
      dropped_reported_ = dropped;
      last_drop_warning_ = now;
    }
  }
}

void FoxgloveSession::Join(std::int64_t run_id) {
  auto broadcaster = options_.runs->Broadcaster(run_id);
  if (!broadcaster) return;  // ended between the two calls
  json run = {{"id", run_id}};
  if (options_.store) {
    if (auto record = options_.store->GetRun(run_id)) {
      run["name"] = record->name;
      run["preset"] = record->preset ? json(*record->preset) : json(nullptr);
      run["scenario"] = record->scenario;
    }
  }
  const std::weak_ptr<FoxgloveSession> weak = weak_from_this();
  const auto post = output_.post;
  ViewerHandle handle{output_.viewer_key,
                      [weak, post, run_id](Frame frame) {
                        post([weak, run_id, frame = std::move(frame)] {
                          if (auto self = weak.lock()) self->OnRunFrame(run_id, *frame);
                        });
                      },
                      [] {}};  // the status frame before it already ended the run here
  RunFeed& feed = runs_[run_id];
  feed.broadcaster = broadcaster;
  feed.parameters = ParametersOf(run.value("/scenario/controller/params"_json_pointer, json(nullptr)));
  if (!broadcaster->Join(std::move(handle), options_.rate_hz, run, options_.max_viewers_per_run)) {
    runs_.erase(run_id);
    done_runs_.insert(run_id);
    Status(FoxgloveStatusLevel::kWarning, "run " + std::to_string(run_id) + " already has " +
                                              std::to_string(options_.max_viewers_per_run) +
                                              " viewers, the most one run takes (--max-viewers-per-run): not advertised");
  }
}

void FoxgloveSession::OnRunFrame(std::int64_t run_id, const std::string& frame) {
  if (closed_) return;
  auto it = runs_.find(run_id);
  if (it == runs_.end()) return;
  json message;
  try {
    // A sample frame is open, ending in "dropped": (server/live/broadcaster.h); the count is
    // the connection's business, not the channels'.
    message = !frame.empty() && frame.back() == ':' ? json::parse(frame + "0}") : json::parse(frame);
  } catch (const json::exception&) {
    return;  // not from our broadcaster
  }
  const std::string type = message.value("type", "");
  if (type == "sample") return OnSample(it->second, message);
  if (type == "hello") return OnHello(run_id, it->second, message);
  if (type == "event") return OnEvent(run_id, it->second, message);
  if (type == "status") return EndRun(run_id);
}

void FoxgloveSession::OnHello(std::int64_t run_id, RunFeed& feed, const json& hello) {
  if (feed.channel_set || !options_.channel_sets) return;
  const auto names = hello.value("channels", std::vector<std::string>{});
  const auto units = hello.value("channel_units", std::vector<std::string>{});
  json run = hello.value("run", json::object());
  feed.channel_set = options_.channel_sets(run, names, units);
  if (!feed.channel_set) return;
  std::vector<FoxgloveChannelInfo> advertised;
  const std::string prefix = RunPrefix(run_id);
  for (std::size_t i = 0; i < feed.channel_set->channels().size(); ++i) {
    const LiveChannel& channel = feed.channel_set->channels()[i];
    const std::uint32_t id = next_channel_id_++;
    feed.channel_ids.push_back(id);
    channels_[id] = ChannelRef{run_id, i};
    advertised.push_back({id, prefix + channel.topic, "json", channel.schema_name, channel.schema, "jsonschema"});
  }
  if (!advertised.empty()) output_.send_text(AdvertiseMessage(advertised));
}

void FoxgloveSession::OnSample(RunFeed& feed, const json& sample) {
  if (!feed.channel_set) return;
  // Nothing is built for a run whose channels nobody subscribed to.
  bool wanted = false;
  for (const auto& [subscription, channel] : subscriptions_)
    for (std::uint32_t id : feed.channel_ids) wanted = wanted || id == channel;
  if (!wanted) return;
  const json& values_json = sample["values"];
  if (!values_json.is_array()) return;
  values_.clear();
  for (const json& value : values_json) values_.push_back(NumberOf(value));
  horizon_.clear();
  if (auto horizon = sample.find("horizon"); horizon != sample.end() && horizon->is_array())
    for (const json& pose : *horizon)
      if (pose.is_array() && pose.size() == 3) horizon_.emplace_back(NumberOf(pose[0]), NumberOf(pose[1]), NumberOf(pose[2]));
  messages_.clear();
  feed.channel_set->Messages(values_, horizon_, feed.first_sample, messages_);
  feed.first_sample = false;
  for (const LiveMessage& message : messages_) {
    if (message.channel >= feed.channel_ids.size()) continue;
    const std::uint32_t channel_id = feed.channel_ids[message.channel];
    for (const auto& [subscription, channel] : subscriptions_)
      if (channel == channel_id) output_.send_binary(MessageDataFrame(subscription, message.log_time_ns, message.payload));
  }
}

void FoxgloveSession::OnEvent(std::int64_t run_id, RunFeed& feed, const json& event) {
  if (event.value("kind", "") != "params_changed") return;
  const json parameters = ParametersOf(event.value("/data/parameters"_json_pointer, json(nullptr)));
  json changed = json::object();
  const std::string prefix = RunPrefix(run_id) + "/";
  for (const auto& [name, value] : parameters.items()) {
    if (feed.parameters.contains(name) && feed.parameters[name] == value) continue;
    feed.parameters[name] = value;
    if (parameter_subscriptions_.count(prefix + name)) changed[prefix + name] = value;
  }
  if (!changed.empty()) output_.send_text(ParameterValuesMessage(changed, std::nullopt));
}

void FoxgloveSession::EndRun(std::int64_t run_id) {
  auto it = runs_.find(run_id);
  if (it == runs_.end()) return;
  const std::vector<std::uint32_t> ids = it->second.channel_ids;
  for (std::uint32_t id : ids) {
    channels_.erase(id);
    std::erase_if(subscriptions_, [id](const auto& entry) { return entry.second == id; });
  }
  runs_.erase(it);
  done_runs_.insert(run_id);
  if (!ids.empty()) output_.send_text(UnadvertiseMessage(ids));
}

void FoxgloveSession::OnText(std::string_view text) {
  if (closed_) return;
  try {
    std::visit(
        [this](const auto& message) {
          using T = std::decay_t<decltype(message)>;
          if constexpr (std::is_same_v<T, FoxgloveSubscribe>) Subscribe(message);
          else if constexpr (std::is_same_v<T, FoxgloveUnsubscribe>) Unsubscribe(message);
          else if constexpr (std::is_same_v<T, FoxgloveGetParameters>) GetParameters(message);
          else if constexpr (std::is_same_v<T, FoxgloveSetParameters>) SetParameters(message);
          else ParameterUpdates(message);
        },
        ParseFoxgloveClientMessage(text));
  } catch (const FoxgloveProtocolError& error) {
    Status(FoxgloveStatusLevel::kError, error.what());
  }
}

void FoxgloveSession::OnBinary(std::string_view bytes) {
  if (closed_) return;
  Status(FoxgloveStatusLevel::kError,
         "binary client messages (opcode " + (bytes.empty() ? std::string("none") : std::to_string(static_cast<unsigned>(
                                                                                     static_cast<unsigned char>(bytes[0])))) +
             ") are not taken: this server has neither the clientPublish nor the services capability");
}

void FoxgloveSession::Subscribe(const FoxgloveSubscribe& message) {
  for (const auto& entry : message.subscriptions) {
    if (!channels_.count(entry.channel_id)) {
      Status(FoxgloveStatusLevel::kError, "subscribe: channel " + std::to_string(entry.channel_id) +
                                              " is not advertised (its run may have ended): subscription " +
                                              std::to_string(entry.id) + " refused");
      continue;
    }
    if (subscriptions_.count(entry.id)) {
      Status(FoxgloveStatusLevel::kError, "subscribe: subscription id " + std::to_string(entry.id) +
                                              " is in use already: unsubscribe it first");
      continue;
    }
    if (subscriptions_.size() >= kMaxSubscriptionsPerClient) {
      Status(FoxgloveStatusLevel::kError, "subscribe: subscription " + std::to_string(entry.id) + " refused: at most " +
                                              std::to_string(kMaxSubscriptionsPerClient) +
                                              " subscriptions per client");
      continue;
    }
    subscriptions_[entry.id] = entry.channel_id;
    // The static entities (a scene's path, walls) go out again with the next sample, for this
    // subscriber.
    const auto run = runs_.find(channels_[entry.channel_id].run_id);
    if (run != runs_.end()) run->second.first_sample = true;
  }
}

void FoxgloveSession::Unsubscribe(const FoxgloveUnsubscribe& message) {
  for (std::uint32_t id : message.subscription_ids)
    if (!subscriptions_.erase(id))
      Status(FoxgloveStatusLevel::kError, "unsubscribe: no subscription with id " + std::to_string(id));
}

bool FoxgloveSession::SplitParameterName(const std::string& full, std::int64_t& run_id, std::string& name) {
  constexpr std::string_view kPrefix = "/run/";
  if (full.compare(0, kPrefix.size(), kPrefix) != 0) return false;
  const std::size_t slash = full.find('/', kPrefix.size());
  if (slash == std::string::npos || slash + 1 >= full.size()) return false;
  const char* begin = full.data() + kPrefix.size();
  const char* end = full.data() + slash;
  const auto result = std::from_chars(begin, end, run_id);
  if (result.ec != std::errc() || result.ptr != end || run_id <= 0) return false;
  name = full.substr(slash + 1);
  return true;
}

void FoxgloveSession::GetParameters(const FoxgloveGetParameters& message) {
  json values = json::object();
  if (message.names.empty()) {
    for (const auto& [run_id, feed] : runs_)
      for (const auto& [name, value] : feed.parameters.items()) values[RunPrefix(run_id) + "/" + name] = value;
  } else {
    std::string unknown;
    for (const std::string& full : message.names) {
      std::int64_t run_id = 0;
      std::string name;
      auto run = SplitParameterName(full, run_id, name) ? runs_.find(run_id) : runs_.end();
      if (run != runs_.end() && run->second.parameters.contains(name)) values[full] = run->second.parameters[name];
      else unknown += (unknown.empty() ? "" : ", ") + Quoted(full);
    }
    if (!unknown.empty())
      Status(FoxgloveStatusLevel::kWarning, "getParameters: no parameter " + unknown +
                                                " (names are /run/<id>/<controller parameter> of a queued or running run)");
  }
  output_.send_text(ParameterValuesMessage(values, message.request_id));
}

void FoxgloveSession::SetParameters(const FoxgloveSetParameters& message) {
  // One change per run, so that a run's gains change together at one control tick.
  std::map<std::int64_t, json> changes;
  for (const auto& entry : message.parameters) {
    std::int64_t run_id = 0;
    std::string name;
    const std::string shown = Quoted(entry.name) + " = " + RenderValue(entry.value);
    if (!SplitParameterName(entry.name, run_id, name) || !runs_.count(run_id)) {
      Status(FoxgloveStatusLevel::kError, "setParameters refused " + shown +
                                              ": names are /run/<id>/<controller parameter> of a queued or running run");
      continue;
    }
    if (!IsParameterValue(entry.value)) {
      Status(FoxgloveStatusLevel::kError,
             "setParameters refused " + shown + ": the value must be a number, a boolean or an array of numbers");
      continue;
    }
    changes[run_id][name] = entry.value;
  }
  json answered = json::object();
  for (const auto& [run_id, params] : changes) {
    const auto outcome = options_.runs ? options_.runs->ChangeParameters(run_id, params) : RunManager::ChangeOutcome{};
    const std::string prefix = RunPrefix(run_id) + "/";
    switch (outcome.result) {
      case RunManager::ChangeResult::kAccepted:
        for (const auto& [name, value] : params.items()) answered[prefix + name] = value;
        continue;
      case RunManager::ChangeResult::kRejected:
        for (const ValidationIssue& issue : outcome.issues.issues()) {
          // The issue's pointer is /params/<name>: shown as the Foxglove name.
          std::string name = issue.pointer.rfind("/params/", 0) == 0 ? prefix + issue.pointer.substr(8) : issue.pointer;
          Status(FoxgloveStatusLevel::kError, "setParameters refused " + Quoted(name) +
                                                  (issue.got.empty() ? "" : " = " + issue.got) + ": " + issue.rule);
        }
        break;
      case RunManager::ChangeResult::kNotStarted:
        Status(FoxgloveStatusLevel::kError, "setParameters refused for run " + std::to_string(run_id) +
                                                ": the run is still queued; its gains can change once it runs");
        break;
      case RunManager::ChangeResult::kNotActive:
        Status(FoxgloveStatusLevel::kError,
               "setParameters refused for run " + std::to_string(run_id) + ": the run has ended");
        break;
    }
    // Refused: the client is told the values that stand.
    const auto run = runs_.find(run_id);
    for (const auto& [name, value] : params.items())
      if (run != runs_.end() && run->second.parameters.contains(name)) answered[prefix + name] = run->second.parameters[name];
  }
  if (message.request_id) output_.send_text(ParameterValuesMessage(answered, message.request_id));
}

void FoxgloveSession::ParameterUpdates(const FoxgloveParameterUpdates& message) {
  if (message.subscribe && parameter_subscriptions_.size() + message.names.size() > kMaxListEntries * 10) {
    Status(FoxgloveStatusLevel::kError, "subscribeParameterUpdates refused: at most " +
                                            std::to_string(kMaxListEntries * 10) + " parameter names per client");
    return;
  }
  for (const std::string& name : message.names) {
    if (message.subscribe) parameter_subscriptions_.insert(name);
    else parameter_subscriptions_.erase(name);
  }
}

void FoxgloveSession::Status(FoxgloveStatusLevel level, const std::string& message) {
  output_.send_text(StatusMessage(level, message));
}

void FoxgloveSession::ServerStopping() {
  for (auto& [run_id, feed] : runs_)
    if (feed.broadcaster) feed.broadcaster->ServerStopping(output_.viewer_key);
}

void FoxgloveSession::Close() {
  if (closed_) return;
  closed_ = true;
  for (auto& [run_id, feed] : runs_)
    if (feed.broadcaster) feed.broadcaster->Leave(output_.viewer_key);
  runs_.clear();
  channels_.clear();
  subscriptions_.clear();
}

}  // namespace wmrlab
