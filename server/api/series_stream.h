#pragma once
// The bodies of GET /api/runs/{id}/series (JSON, CSV, f64) and GET /api/runs/{id}/export,
// produced piece by piece from the store (server/transport/streamed_body.h) instead of built whole: a
// run of millions of samples goes out while at most about kStreamPieceValues sample values
// (512 KiB of doubles, plus their text) are held at once. Each piece reads a few of the run's
// chunks with Store::ReadSeriesChunks, so no read snapshot stays open between pieces.
//
// The bytes are those of the whole-body forms: the series forms are the same byte for byte as
// SeriesResponse (also used, whole, for a downsampled series, whose size max_points bounds);
// the export is the same JSON document as the one built in memory before (same keys in the
// same order, the same values; numbers are written in their shortest round-trip form).

#include <cstdint>
#include <memory>

#include "server/common/http_types.h"
#include "server/storage/store.h"
#include "server/transport/streamed_body.h"

namespace wmrlab {

// Sample values one piece reads at most (unless one chunk of one channel is larger): 512 KiB
// of doubles, whose text is about 1.5 MiB.
inline constexpr std::size_t kStreamPieceValues = std::size_t{64} << 10;

enum class SeriesFormat { kJson, kCsv, kFloat64 };

// The whole response for a series already read (a downsampled one): the format's body and
// headers, Content-Length set.
// `units` (one per series channel, in its order; GET .../series?units=1) adds the units: a
// second CSV header row, a "units" array in JSON, an X-Wmrlab-Units header for f64.
Response SeriesResponse(std::int64_t run_id, const Series& series, SeriesFormat format,
                        const std::vector<std::string>& units = {});

// The window of `plan` min/max-downsampled to `max_points` rows exactly as Store::GetSeries
// downsamples, read a few chunks at a time: what is held is the reduced columns (max_points
// values a channel), never the window.
Series DownsampleSeries(Store& store, std::int64_t run_id, const SeriesPlan& plan, std::size_t max_points,
                        std::size_t piece_values = kStreamPieceValues);

// The response for `plan`'s window, not downsampled: its headers, and its body streamed (or
// joined, see StreamOrBuffer). `piece_values` is for tests.
Response StreamedSeriesResponse(Store& store, std::int64_t run_id, SeriesPlan plan, SeriesFormat format,
                                std::size_t piece_values = kStreamPieceValues,
                                const std::vector<std::string>& units = {});

// The export document of `run` {"events": [...], "run": {...}, "series": {"channels": [...],
// "values": {name: [...]}}} over `plan` (every channel, the whole run), streamed.
std::shared_ptr<BodyProducer> MakeExportProducer(Store& store, RunRecord run, SeriesPlan plan,
                                                 std::size_t piece_values = kStreamPieceValues);

}  // namespace wmrlab
