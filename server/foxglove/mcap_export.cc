#include "server/foxglove/mcap_export.h"

#include <algorithm>
#include <map>
#include <span>
#include <utility>
#include <vector>

#include "server/common/version.h"
#include "server/foxglove/foxglove_channels.h"
#include "server/foxglove/mcap_writer.h"
#include "server/foxglove/stored_sample_pages.h"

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
      : run(std::move(r)), pages(s, run.id, std::move(p), piece_values) {}

  RunRecord run;
  StoredSamplePages pages;
  std::string pending;
  std::unique_ptr<McapWriter> writer;
  std::shared_ptr<const FoxgloveChannelSet> channels;
  std::unique_ptr<FoxgloveSampleEncoder> encoder;
  std::vector<std::uint16_t> channel_ids;
  std::vector<double> values;  // one sample, in plan channels order
  std::vector<FoxgloveMessage> messages;
  std::size_t row = 0;  // the next sample of the page read last
  bool static_sent = false;
  bool finished = false;

  void Begin() {
    const SeriesPlan& plan = pages.plan();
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
  }

  void Write(const FoxgloveMessage& message) {
    writer->AddMessage(channel_ids[message.channel], message.log_time_ns, message.log_time_ns, message.payload);
  }

  bool more() const { return row < pages.rows() || pages.more(); }

  // Samples' messages until the writer handed on about kMcapPieceBytes (or the page ends): the
  // text is a few hundred times the size of the values, so a piece is cut by its bytes.
  std::size_t Piece() {
    if (row == pages.rows()) {
      pages.ReadNext();
      row = 0;
    }
    for (; row < pages.rows() && pending.size() < kMcapPieceBytes; ++row) {
      pages.Row(row, values);
      if (!static_sent) {
        Write(encoder->StaticMessage(SimulatedTimeNs(values[static_cast<std::size_t>(channels->time_index())])));
        static_sent = true;
      }
      messages.clear();
      encoder->SampleMessages(values, {}, messages);
      for (const auto& message : messages) Write(message);
    }
    return pages.held_bytes();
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
  } else if (s.more()) {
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
