#include "server/foxglove/mcap_export.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/foxglove/mcap_writer.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// A finished one-robot run of `samples` samples (t = i * 0.01, the robot on the unit circle),
// chunked as the StoreWriter chunks.
std::int64_t StoreCircleRun(Store& store, std::size_t samples) {
  const json scenario = {{"plant", {{"type", "unicycle"}, {"params", json::object()}}},
                         {"reference", {{"type", "circle"}, {"params", {{"center", {0.0, 0.0}}, {"radius", 1.0}, {"rate", 0.5}, {"phase", 0.0}}}}},
                         {"controller", {{"type", "kanayama"}, {"params", json::object()}}},
                         {"duration", static_cast<double>(samples) * 0.01}};
  const std::int64_t id = store.CreateRun(NewRun{"circle", std::nullopt, "kanayama", scenario, "test-1"}, json{{"seed", 1}});
  const std::vector<std::string> names = {"t", "x", "y", "theta", "x_ref", "y_ref", "theta_ref", "x_e"};
  auto tx = store.BeginWrite();
  tx->MarkRunning(id, names, UnixMillisNow(), {"s", "m", "m", "rad", "m", "m", "rad", "m"});
  std::vector<std::vector<double>> columns(names.size());
  std::int64_t chunk = 0;
  for (std::size_t first = 0; first < samples; first += kSamplesPerChunk, ++chunk) {
    const std::size_t count = std::min(kSamplesPerChunk, samples - first);
    for (auto& column : columns) column.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
      const double t = static_cast<double>(first + i) * 0.01;
      const std::vector<double> row = {t, std::cos(t), std::sin(t), t + 1.5707963, std::cos(t), std::sin(t), t + 1.5707963, 1e-3 * t};
      for (std::size_t c = 0; c < row.size(); ++c) columns[c][i] = row[c];
    }
    tx->PutChunk(id, ChunkData{chunk, static_cast<std::int64_t>(first), columns});
  }
  tx->SetSampleCount(id, static_cast<std::int64_t>(samples), 0);
  tx->Finish(id, "finished", "done", static_cast<double>(samples) * 0.01, 10, 0.5, json{{"rms", 0.25}}, UnixMillisNow());
  tx->Commit();
  return id;
}

std::string ExportWhole(Store& store, std::int64_t id, std::size_t* pieces = nullptr, std::size_t* peak = nullptr,
                        std::uint64_t* messages = nullptr) {
  McapRunExport exporter(store, *store.GetRun(id), *store.PlanSeries(id, SeriesQuery{}));
  std::string file;
  std::size_t count = 0;
  while (auto piece = exporter.Next()) {
    file += *piece;
    ++count;
  }
  if (pieces) *pieces = count;
  if (peak) *peak = exporter.peak_bytes();
  if (messages) *messages = exporter.messages_written();
  return file;
}

TEST(McapExport, ALargeRunIsStreamedInPiecesHoldingABoundedAmount) {
  testing::ScratchDirectory scratch("wmrlab_mcap_export_test");
  Store store((scratch / "store.db").string());
  const std::size_t samples = 60000;
  const std::int64_t id = StoreCircleRun(store, samples);
  std::size_t pieces = 0, peak = 0;
  std::uint64_t messages = 0;
  const std::string file = ExportWhole(store, id, &pieces, &peak, &messages);
  std::printf("MCAP export of %zu samples: %zu bytes in %zu pieces, peak %zu bytes held\n", samples, file.size(), pieces, peak);
  EXPECT_EQ(messages, 4 * samples + 1);  // tf, pose, scene, state a sample; /scene/static once
  EXPECT_GT(file.size(), std::size_t{40} << 20);
  EXPECT_LE(peak, std::size_t{8} << 20);
  EXPECT_GT(pieces, 10u);
  EXPECT_EQ(file.substr(0, 8), std::string("\x89MCAP0\r\n", 8));
  EXPECT_EQ(file.substr(file.size() - 8), std::string("\x89MCAP0\r\n", 8));
}

TEST(McapExport, TheSameRunGivesTheSameBytesAndHoldsItsMetadata) {
  testing::ScratchDirectory scratch("wmrlab_mcap_export_test");
  Store store((scratch / "store.db").string());
  const std::int64_t id = StoreCircleRun(store, 2500);
  const std::string first = ExportWhole(store, id);
  EXPECT_EQ(first, ExportWhole(store, id));
  EXPECT_NE(first.find("\"seed\":1"), std::string::npos);  // the manifest metadata
  EXPECT_NE(first.find("scenario"), std::string::npos);
  EXPECT_EQ(McapFileName(id), "run-" + std::to_string(id) + ".mcap");
}

TEST(McapExport, ARunWithoutSamplesIsAValidEmptyRecording) {
  testing::ScratchDirectory scratch("wmrlab_mcap_export_test");
  Store store((scratch / "store.db").string());
  const std::int64_t id = StoreCircleRun(store, 0);
  std::uint64_t messages = 0;
  const std::string file = ExportWhole(store, id, nullptr, nullptr, &messages);
  EXPECT_EQ(messages, 1u);  // /scene/static only
  EXPECT_EQ(file.substr(file.size() - 8), std::string("\x89MCAP0\r\n", 8));
}

}  // namespace
}  // namespace wmrlab
