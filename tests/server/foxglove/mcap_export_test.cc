#include "server/foxglove/mcap_export.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/foxglove/mcap_writer.h"
#include "tests/server/foxglove/stored_circle_run.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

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
