#include "server/foxglove/mcap_export.h"

#include <algorithm>
#include <map>
#include <span>
#include <utility>
#include <vector>

#include "server/common/version.h"
#include "server/foxglove/foxglove_channels.h"
#include "server/foxglove/mcap_writer.h"

namespace wmrlab {
namespace {

using nlohmann::json;

std::string Text(const json& value) { return value.dump(-1, ' ', false, json::error_handler_t::replace); }

std::map<std::string, std::string> RunMetadata(const RunRecord& run) {
  std::map<std::string, std::string> out = {{"id", std::to_string(run.id)},
                                            {"name", run.name},
                                            {"controller", run.controller},
                                            {"status", run.status},
                                            {"sample_count", std::to_string(run.sample_count)},
                                            {"code_version", run.code_version},
                                            {"created_at_ms", std::to_string(run.created_at_ms)},
                                            {"time_base", "log times are nanoseconds of simulated time (t = 0 s is 0 ns)"}};
  if (run.preset) out["preset"] = *run.preset;
  if (run.end_time) out["end_time_s"] = Text(*run.end_time);
  if (!run.message.empty()) out["message"] = run.message;
  return out;
}

std::map<std::string, std::string> ManifestMetadata(const json& manifest) {
  std::map<std::string, std::string> out;
  if (manifest.is_object())
    for (const auto& [key, value] : manifest.items()) out[key] = value.is_string() ? value.get<std::string>() : Text(value);
  out["json"] = Text(manifest);
  return out;
}

}  // namespace

struct McapRunExport::State {
  State(Store& s, RunRecord r, SeriesPlan p, std::size_t piece_values)
      : store(s), run(std::move(r)), plan(std::move(p)),
        piece_samples(std::max<std::size_t>(1, piece_values / std::max<std::size_t>(1, plan.channels.size()))) {}

  Store& store;
  RunRecord run;
  SeriesPlan plan;
  std::size_t piece_samples;
  std::string pending;
  std::unique_ptr<McapWriter> writer;
  std::shared_ptr<const FoxgloveChannelSet> channels;
  std::unique_ptr<FoxgloveSampleEncoder> encoder;
  std::vector<std::uint16_t> channel_ids;
  std::vector<std::vector<double>> columns;
  std::vector<double> row;
  std::vector<FoxgloveMessage> messages;
  std::size_t next_chunk = 0;
  bool static_sent = false;
  bool finished = false;

  void Begin() {
    std::vector<std::string> units;
    for (int index : plan.channel_indices) {
      const auto i = static_cast<std::size_t>(index);
      units.push_back(i < run.channel_units.size() ? run.channel_units[i] : "");
    }
    channels = std::make_shared<const FoxgloveChannelSet>(run.scenario, plan.channels, std::move(units));
    encoder = std::make_unique<FoxgloveSampleEncoder>(channels);
    McapWriter::Options options;
    options.library = "wmrlab " + CodeVersion();
    writer = std::make_unique<McapWriter>([this](std::string_view bytes) { pending.append(bytes); }, options);
    std::map<std::pair<std::string, std::string>, std::uint16_t> schemas;
    for (const FoxgloveChannel& channel : channels->channels()) {
      auto [it, added] = schemas.try_emplace({channel.schema_name, channel.schema}, 0);
      if (added) it->second = writer->AddSchema(channel.schema_name, channel.schema_encoding, channel.schema);
      channel_ids.push_back(writer->AddChannel(it->second, channel.topic, channel.encoding));
    }
    writer->AddMetadata("run", RunMetadata(run));
    writer->AddMetadata("scenario", {{"json", Text(run.scenario)}});
    if (!run.manifest.is_null()) writer->AddMetadata("manifest", ManifestMetadata(run.manifest));
    columns.resize(plan.channels.size());
  }

  void Write(const FoxgloveMessage& message) {
    writer->AddMessage(channel_ids[message.channel], message.log_time_ns, message.log_time_ns, message.payload);
  }

  // One group of store chunks: every channel's values, then the samples' messages.
  std::size_t Piece() {
    const std::size_t first = next_chunk;
    std::size_t samples = 0;
    while (next_chunk < plan.chunks.size() && (next_chunk == first || samples + plan.chunks[next_chunk].take <= piece_samples))
      samples += plan.chunks[next_chunk++].take;
    const std::span<const SeriesChunkSpan> group = std::span<const SeriesChunkSpan>(plan.chunks).subspan(first, next_chunk - first);
    std::size_t held = 0;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      columns[c].clear();
      store.ReadSeriesChunks(run.id, plan.channel_indices[c], group, columns[c]);
      if (columns[c].size() != samples) throw StoreError("run " + std::to_string(run.id) + ": a channel's samples changed while exported");
      held += columns[c].capacity() * sizeof(double);
    }
    row.resize(columns.size());
    for (std::size_t i = 0; i < samples; ++i) {
      for (std::size_t c = 0; c < columns.size(); ++c) row[c] = columns[c][i];
      if (!static_sent) {
        Write(encoder->StaticMessage(SimulatedTimeNs(row[static_cast<std::size_t>(channels->time_index())])));
        static_sent = true;
      }
      messages.clear();
      encoder->SampleMessages(row, {}, messages);
      for (const auto& message : messages) Write(message);
    }
    return held;
  }
};

McapRunExport::McapRunExport(Store& store, RunRecord run, SeriesPlan plan, std::size_t piece_values)
    : state_(std::make_unique<State>(store, std::move(run), std::move(plan), piece_values)) {}

McapRunExport::~McapRunExport() = default;

std::uint64_t McapRunExport::messages_written() const {
  return state_->writer ? state_->writer->statistics().message_count : 0;
}

std::optional<std::string> McapRunExport::Next() {
  State& s = *state_;
  if (s.finished) return std::nullopt;
  std::size_t held = 0;
  if (!s.writer) {
    s.Begin();
  } else if (s.next_chunk < s.plan.chunks.size()) {
    held = s.Piece();
  } else {
    if (!s.static_sent) s.Write(s.encoder->StaticMessage(0));  // a run without samples
    s.writer->Finish();
    s.finished = true;
  }
  peak_bytes_ = std::max(peak_bytes_, held + s.pending.capacity() + s.writer->peak_chunk_bytes());
  std::string piece = std::move(s.pending);
  s.pending.clear();
  return piece;
}

std::string McapFileName(std::int64_t run_id) { return "run-" + std::to_string(run_id) + ".mcap"; }

}  // namespace wmrlab
