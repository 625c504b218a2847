#pragma once
// A stored run as an MCAP file (server/foxglove/mcap_writer.h) on the channels of
// server/foxglove/foxglove_channels.h, produced piece by piece so that a run of millions of
// samples is never held whole: each piece reads a few of the store's chunks of every channel
// (Store::ReadSeriesChunks, its own short read, no snapshot held between pieces), encodes their
// samples and hands on the MCAP bytes the writer completed. Held at once: the columns of one
// piece (at most about piece_values doubles), the writer's open chunk and the bytes of one piece.
//
// File layout: Header; the schemas and channels; Metadata records "run" (id, name, preset,
// controller, status, sample_count, ...), "scenario" ({"json": the run's scenario}) and
// "manifest" (its top-level keys, strings as they are and other values as JSON text, plus
// "json": the whole of GET /api/runs/{id}/manifest; absent for runs stored before manifests);
// /scene/static once at the first sample's time; then every sample's messages in time order.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "server/storage/store.h"

namespace wmrlab {

// Sample values one piece reads at most (unless one store chunk of every channel is larger).
inline constexpr std::size_t kMcapPieceValues = std::size_t{64} << 10;

class McapRunExport {
 public:
  // `plan`: Store::PlanSeries(run.id, SeriesQuery{}) (every channel, the whole run).
  McapRunExport(Store& store, RunRecord run, SeriesPlan plan, std::size_t piece_values = kMcapPieceValues);
  ~McapRunExport();
  McapRunExport(const McapRunExport&) = delete;
  McapRunExport& operator=(const McapRunExport&) = delete;

  // The next bytes of the file, or nullopt once it is complete. StoreError when the run's
  // samples vanish meanwhile (deleted).
  std::optional<std::string> Next();
  // The most bytes held at once (columns, the writer's open chunk, the piece handed out).
  std::size_t peak_bytes() const { return peak_bytes_; }
  std::uint64_t messages_written() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
  std::size_t peak_bytes_ = 0;
};

// "run-<id>.mcap"
std::string McapFileName(std::int64_t run_id);

}  // namespace wmrlab
