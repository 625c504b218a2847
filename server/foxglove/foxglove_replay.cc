#include "server/foxglove/foxglove_replay.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <type_traits>
#include <variant>

#include <nlohmann/json.hpp>

#include "server/common/json_response.h"
#include "server/foxglove/foxglove_channels.h"
#include "server/foxglove/foxglove_protocol.h"
#include "server/foxglove/stored_sample_pages.h"

namespace wmrlab {

using json = nlohmann::json;

namespace {

// Playback starts this long after the first subscription, so that the subscriptions a client
// sends together (one subscribe per channel, as FoxgloveClient.subscribe does) all get the
// first sample.
constexpr std::chrono::milliseconds kReplayStartDelay{100};

}  // namespace

// Read and encoded by one pool job at a time (a replay has at most one in flight; the pool's
// queue orders them), so only `cancelled` is shared with the strand.
struct FoxgloveReplay::Source {
  Store* store = nullptr;
  std::int64_t run_id = 0;
  std::atomic<bool> cancelled{false};
  std::unique_ptr<StoredSamplePages> pages;
  std::shared_ptr<const FoxgloveChannelSet> channels;
  std::unique_ptr<FoxgloveSampleEncoder> encoder;
  std::vector<double> values;
  std::vector<FoxgloveMessage> encoded;
  std::size_t row = 0;  // the next row of the page read last

  bool more() const { return (pages && row < pages->rows()) || (pages && pages->more()); }

  // The next kReplayPageSamples samples (fewer at the end).
  Page Encode() {
    Page page;
    const auto t = static_cast<std::size_t>(channels->time_index());
    while (page.samples.size() < kReplayPageSamples && more()) {
      if (row == pages->rows()) {
        pages->ReadNext();
        row = 0;
        continue;
      }
      pages->Row(row++, values);
      encoded.clear();
      encoder->SampleMessages(values, {}, encoded);
      Sample sample;
      sample.ns = SimulatedTimeNs(values[t]);
      sample.messages.reserve(encoded.size());
      for (FoxgloveMessage& message : encoded)
        sample.messages.push_back({message.channel, message.log_time_ns, std::move(message.payload)});
      page.samples.push_back(std::move(sample));
    }
    page.last = !more();
    return page;
  }
};

FoxgloveReplay::FoxgloveReplay(FoxgloveReplayOptions options, FoxgloveReplayOutput output)
    : options_(std::move(options)), output_(std::move(output)), source_(std::make_shared<Source>()) {
  source_->store = options_.store;
  source_->run_id = options_.run_id;
}

FoxgloveReplay::~FoxgloveReplay() { source_->cancelled = true; }

void FoxgloveReplay::Open() {
  json metadata = {{"version", options_.version},
                   {"replay", std::to_string(options_.run_id)},
                   {"speed", std::to_string(options_.speed)},
                   {"topics", "/run/" + std::to_string(options_.run_id) + "/..."}};
  output_.send_text(ServerInfoMessage({"time"}, metadata, output_.session_id));
  const std::weak_ptr<FoxgloveReplay> weak = weak_from_this();
  const auto source = source_;
  const auto post = output_.post;
  const bool admitted = output_.offload(
      [weak, source, post] {
        if (source->cancelled) return;
        std::vector<LiveChannel> channels;
        std::string static_payload, error;
        std::int64_t sample_count = 0;
        try {
          auto run = source->store->GetRun(source->run_id);
          auto plan = run ? source->store->PlanSeries(source->run_id, SeriesQuery{}) : std::nullopt;
          if (!run || !plan) throw StoreError("run " + std::to_string(source->run_id) + " is gone (deleted)");
          sample_count = run->sample_count;
          std::vector<std::string> units;
          for (int index : plan->channel_indices) {
            const auto i = static_cast<std::size_t>(index);
            units.push_back(i < run->channel_units.size() ? run->channel_units[i] : "");
          }
          source->channels = std::make_shared<const FoxgloveChannelSet>(run->scenario, plan->channels, std::move(units));
          source->encoder = std::make_unique<FoxgloveSampleEncoder>(source->channels);
          source->pages = std::make_unique<StoredSamplePages>(*source->store, source->run_id, std::move(*plan), kReplayReadValues);
          // The first sample's time stamps /scene/static, as in the MCAP export.
          std::uint64_t first_ns = 0;
          if (source->pages->more() && source->pages->ReadNext() > 0) {
            source->pages->Row(0, source->values);
            first_ns = SimulatedTimeNs(source->values[static_cast<std::size_t>(source->channels->time_index())]);
          }
          static_payload = source->encoder->StaticMessage(first_ns).payload;
          for (const FoxgloveChannel& channel : source->channels->channels())
            channels.push_back({channel.topic, channel.schema_name, channel.schema});
        } catch (const std::exception& e) {
          error = e.what();
        }
        post([weak, channels = std::move(channels), static_payload = std::move(static_payload), sample_count, error] {
          if (auto self = weak.lock()) self->OnLoaded(channels, static_payload, sample_count, error);
        });
      },
      false);
  if (!admitted) {
    Status(2, "replay of run " + std::to_string(options_.run_id) +
                  " refused: the server is busy sending stored runs; connect again in a moment");
    output_.close();
  }
}

void FoxgloveReplay::OnLoaded(std::vector<LiveChannel> channels, std::string static_payload, std::int64_t sample_count,
                              const std::string& error) {
  if (closed_) return;
  if (!error.empty()) {
    Status(2, "replay of run " + std::to_string(options_.run_id) + " failed: " + error);
    output_.close();
    return;
  }
  loaded_ = true;
  sample_count_ = sample_count;
  static_payload_ = std::move(static_payload);
  std::vector<FoxgloveChannelInfo> advertised;
  const std::string prefix = "/run/" + std::to_string(options_.run_id);
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const std::uint32_t id = static_cast<std::uint32_t>(i + 1);
    channel_ids_.push_back(id);
    channels_[id] = i;
    if (channels[i].topic == "/scene/static") static_channel_ = i;
    advertised.push_back({id, prefix + channels[i].topic, "json", channels[i].schema_name, channels[i].schema, "jsonschema"});
  }
  output_.send_text(AdvertiseMessage(advertised));
}

void FoxgloveReplay::RequestPage() {
  if (page_in_flight_ || read_all_ || closed_ || !loaded_) return;
  page_in_flight_ = true;
  const std::weak_ptr<FoxgloveReplay> weak = weak_from_this();
  const auto source = source_;
  const auto post = output_.post;
  output_.offload(
      [weak, source, post] {
        if (source->cancelled) return;
        Page page;
        try {
          page = source->Encode();
        } catch (const std::exception& e) {
          page.samples.clear();
          page.last = true;
          page.error = e.what();
        }
        post([weak, page = std::move(page)]() mutable {
          if (auto self = weak.lock()) self->OnPage(std::move(page));
        });
      },
      true);
}

void FoxgloveReplay::OnPage(Page page) {
  page_in_flight_ = false;
  if (closed_) return;
  if (!page.error.empty()) {
    Status(2, "replay of run " + std::to_string(options_.run_id) + " stopped: " + page.error);
    read_all_ = true;
  }
  read_all_ = read_all_ || page.last;
  if (!page.samples.empty()) {
    if (!playing_) {
      playing_ = true;
      play_ns_ = page.samples.front().ns;
      last_sent_ns_ = play_ns_;
      last_tick_ = std::chrono::steady_clock::now();
    }
    for (Sample& sample : page.samples) ready_.push_back(std::move(sample));
  }
  if (!playing_ && read_all_) return End();  // a run without samples
  Tick();
}

std::size_t FoxgloveReplay::FramesOf(const Sample& sample) const {
  std::size_t frames = 0;
  for (const LiveMessage& message : sample.messages)
    for (const auto& [subscription, channel] : subscriptions_) frames += channel == message.channel ? 1 : 0;
  return frames;
}

void FoxgloveReplay::Tick() {
  tick_scheduled_ = false;
  if (closed_ || ended_ || !playing_) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed_ns = static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(now - last_tick_).count());
  last_tick_ = now;
  play_ns_ += static_cast<std::uint64_t>(std::max(0.0, elapsed_ns * options_.speed));
  // The samples due by now, as far as the connection's queue takes them.
  const std::size_t queued = output_.backlog();
  std::size_t room = queued < kReplayBacklogFrames ? kReplayBacklogFrames - queued : 0;
  std::size_t count = 0;
  bool held_back = false;
  while (count < ready_.size() && ready_[count].ns <= play_ns_) {
    const std::size_t frames = FramesOf(ready_[count]) + 1;
    if (frames > room) {
      held_back = true;
      break;
    }
    room -= frames;
    ++count;
  }
  if (count > 0) SendBatch(count);
  // The clock waits for a slow client and for the pool: it resumes from the last sample sent.
  if (held_back || (ready_.empty() && !read_all_)) play_ns_ = std::min(play_ns_, last_sent_ns_);
  if (ready_.size() < kReplayPageSamples) RequestPage();
  if (ready_.empty() && read_all_) return End();
  ScheduleTick();
}

void FoxgloveReplay::ScheduleTick() {
  if (tick_scheduled_) return;
  tick_scheduled_ = true;
  const std::weak_ptr<FoxgloveReplay> weak = weak_from_this();
  output_.post_after(kReplayTick, [weak] {
    if (auto self = weak.lock()) self->Tick();
  });
}

void FoxgloveReplay::SendBatch(std::size_t count) {
  output_.send_binary(TimeFrame(ready_[count - 1].ns));
  for (std::size_t i = 0; i < count; ++i) {
    Sample& sample = ready_.front();
    if (!static_pending_.empty()) {
      for (std::uint32_t subscription : static_pending_)
        output_.send_binary(MessageDataFrame(subscription, sample.ns, static_payload_));
      static_pending_.clear();
    }
    for (const LiveMessage& message : sample.messages)
      for (const auto& [subscription, channel] : subscriptions_)
        if (channel == message.channel)
          output_.send_binary(MessageDataFrame(subscription, message.log_time_ns, message.payload));
    last_sent_ns_ = sample.ns;
    ++samples_sent_;
    ready_.pop_front();
  }
}

void FoxgloveReplay::End() {
  if (ended_) return;
  ended_ = true;
  output_.send_binary(TimeFrame(last_sent_ns_));
  Status(0, "replay of run " + std::to_string(options_.run_id) + " ended: " + std::to_string(samples_sent_) +
                " samples sent, up to t = " + std::to_string(static_cast<double>(last_sent_ns_) * 1e-9) +
                " s; the channels stay advertised; connect again to replay again");
}

void FoxgloveReplay::OnText(std::string_view text) {
  if (closed_) return;
  try {
    std::visit(
        [this](const auto& message) {
          using T = std::decay_t<decltype(message)>;
          if constexpr (std::is_same_v<T, FoxgloveSubscribe>) {
            for (const auto& entry : message.subscriptions) {
              auto channel = channels_.find(entry.channel_id);
              if (channel == channels_.end()) {
                Status(2, "subscribe: channel " + std::to_string(entry.channel_id) + " is not advertised: subscription " +
                              std::to_string(entry.id) + " refused");
              } else if (subscriptions_.count(entry.id)) {
                Status(2, "subscribe: subscription id " + std::to_string(entry.id) +
                              " is in use already: unsubscribe it first");
              } else {
                // At most one subscription per channel id and subscription id: bounded by the
                // channel count times kMaxListEntries.
                if (subscriptions_.size() >= kMaxListEntries) {
                  Status(2, "subscribe: subscription " + std::to_string(entry.id) + " refused: at most " +
                                std::to_string(kMaxListEntries) + " subscriptions per client");
                  continue;
                }
                subscriptions_[entry.id] = channel->second;
                if (static_channel_ && channel->second == *static_channel_) static_pending_.insert(entry.id);
              }
            }
            if (!subscriptions_.empty() && !playing_ && !start_scheduled_) {
              start_scheduled_ = true;
              const std::weak_ptr<FoxgloveReplay> weak = weak_from_this();
              output_.post_after(kReplayStartDelay, [weak] {
                if (auto self = weak.lock()) self->RequestPage();
              });
            }
          } else if constexpr (std::is_same_v<T, FoxgloveUnsubscribe>) {
            for (std::uint32_t id : message.subscription_ids) {
              if (!subscriptions_.erase(id)) Status(2, "unsubscribe: no subscription with id " + std::to_string(id));
              static_pending_.erase(id);
            }
          } else {
            Status(2, "a replay has no parameters (serverInfo claims only the time capability): the run's "
                      "parameters are its scenario's, GET /api/runs/" + std::to_string(options_.run_id));
          }
        },
        ParseFoxgloveClientMessage(text));
  } catch (const FoxgloveProtocolError& error) {
    Status(2, error.what());
  }
}

void FoxgloveReplay::OnBinary(std::string_view bytes) {
  if (closed_) return;
  Status(2, "binary client messages (opcode " +
                (bytes.empty() ? std::string("none") : std::to_string(static_cast<unsigned>(static_cast<unsigned char>(bytes[0])))) +
                ") are not taken: this server has neither the clientPublish nor the services capability");
}

void FoxgloveReplay::Status(int level, const std::string& message) {
  output_.send_text(StatusMessage(static_cast<FoxgloveStatusLevel>(level), message));
}

void FoxgloveReplay::ServerStopping() {
  if (closed_ || channel_ids_.empty()) return;
  output_.send_text(UnadvertiseMessage(channel_ids_));
  channel_ids_.clear();
  channels_.clear();
  subscriptions_.clear();
  ended_ = true;
}

void FoxgloveReplay::Close() {
  closed_ = true;
  source_->cancelled = true;
  ready_.clear();
  subscriptions_.clear();
}

}  // namespace wmrlab
