#include "server/foxglove/mcap_writer.h"

#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

std::uint64_t U64At(const std::string& bytes, std::size_t at) {
  std::uint64_t value = 0;
  for (int i = 7; i >= 0; --i) value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return value;
}
std::uint32_t U32At(const std::string& bytes, std::size_t at) {
  std::uint32_t value = 0;
  for (int i = 3; i >= 0; --i) value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return value;
}

const std::string kMagic("\x89MCAP0\r\n", 8);

TEST(Crc32, IsTheIsoHdlcCrc) {
  EXPECT_EQ(Crc32::Of("123456789"), 0xcbf43926u);
  EXPECT_EQ(Crc32::Of(""), 0u);
  Crc32 pieces;
  pieces.Update("1234");
  pieces.Update("56789");
  EXPECT_EQ(pieces.value(), 0xcbf43926u);
}

// Walks the records of [from, to): {opcode, offset} each.
std::vector<std::pair<int, std::size_t>> Records(const std::string& bytes, std::size_t from, std::size_t to) {
  std::vector<std::pair<int, std::size_t>> records;
  for (std::size_t at = from; at < to;) {
    records.emplace_back(static_cast<unsigned char>(bytes[at]), at);
    at += 9 + U64At(bytes, at + 1);
  }
  return records;
}

TEST(McapWriter, WritesChunksIndexesSummaryAndCrcsAsItGoes) {
  std::string file;
  std::vector<std::size_t> sizes_seen;
  McapWriter::Options options;
  options.chunk_bytes = 200;  // several chunks
  McapWriter writer([&](std::string_view bytes) { file.append(bytes); }, options);
  const std::uint16_t schema = writer.AddSchema("wmrlab.State", "jsonschema", R"({"type":"object"})");
  const std::uint16_t a = writer.AddChannel(schema, "/a", "json");
  const std::uint16_t b = writer.AddChannel(schema, "/b", "json");
  writer.AddMetadata("scenario", {{"json", "{}"}});
  for (std::uint64_t i = 0; i < 40; ++i) {
    writer.AddMessage(a, i * 1000, i * 1000, R"({"x":1})");
    if (i % 2 == 0) writer.AddMessage(b, i * 1000, i * 1000, R"({"y":2})");
    sizes_seen.push_back(file.size());
  }
  EXPECT_GT(sizes_seen[20], sizes_seen[0]);  // chunks left before the end: streamed
  EXPECT_LT(writer.peak_chunk_bytes(), 200u + 64u + 16u * 10u);
  writer.Finish();
  EXPECT_THROW(writer.AddMessage(a, 0, 0, "{}"), std::logic_error);

  ASSERT_GT(file.size(), 16u);
  EXPECT_EQ(file.substr(0, 8), kMagic);
  EXPECT_EQ(file.substr(file.size() - 8), kMagic);
  EXPECT_EQ(writer.bytes_written(), file.size());

  // Footer: summary start, summary offset start, summary CRC over summary..footer prefix.
  const std::size_t footer = file.size() - 8 - (1 + 8 + 20);
  ASSERT_EQ(static_cast<unsigned char>(file[footer]), 0x02);
  const std::size_t summary_start = U64At(file, footer + 9);
  const std::size_t summary_offset_start = U64At(file, footer + 17);
  EXPECT_EQ(U32At(file, footer + 25), Crc32::Of(std::string_view(file).substr(summary_start, footer + 25 - summary_start)));

  // Data section: header, schema, channels, metadata, chunks each followed by message indexes, data end.
  const auto data = Records(file, 8, summary_start);
  ASSERT_GE(data.size(), 6u);
  EXPECT_EQ(data[0].first, 0x01);
  EXPECT_EQ(data[1].first, 0x03);
  EXPECT_EQ(data[2].first, 0x04);
  EXPECT_EQ(data[3].first, 0x04);
  EXPECT_EQ(data[4].first, 0x0C);
  EXPECT_EQ(data.back().first, 0x0F);
  EXPECT_EQ(U32At(file, data.back().second + 9), Crc32::Of(std::string_view(file).substr(0, data.back().second)));
  int chunks = 0;
  for (std::size_t r = 0; r < data.size(); ++r) {
    if (data[r].first != 0x06) continue;
    ++chunks;
    EXPECT_EQ(data[r + 1].first, 0x07);  // a message index after each chunk
    // Chunk: start, end, uncompressed size, crc, compression "", records length, records.
    const std::size_t body = data[r].second + 9;
    const std::size_t size = U64At(file, body + 16);
    EXPECT_EQ(U32At(file, body + 28), 0u);  // compression string length 0
    EXPECT_EQ(U64At(file, body + 32), size);
    EXPECT_EQ(U32At(file, body + 24), Crc32::Of(std::string_view(file).substr(body + 40, size)));
  }
  EXPECT_EQ(chunks, static_cast<int>(writer.statistics().chunk_count));
  EXPECT_GT(chunks, 3);

  // Summary: grouped by opcode; the summary offsets point at each group.
  const auto summary = Records(file, summary_start, summary_offset_start);
  std::vector<int> groups;
  for (const auto& [opcode, at] : summary)
    if (groups.empty() || groups.back() != opcode) groups.push_back(opcode);
  EXPECT_EQ(groups, (std::vector<int>{0x03, 0x04, 0x0B, 0x08, 0x0D}));
  const auto offsets = Records(file, summary_offset_start, footer);
  ASSERT_EQ(offsets.size(), groups.size());
  for (std::size_t g = 0; g < offsets.size(); ++g) {
    EXPECT_EQ(static_cast<unsigned char>(file[offsets[g].second + 9]), groups[g]);
    const std::size_t start = U64At(file, offsets[g].second + 10);
    EXPECT_EQ(static_cast<unsigned char>(file[start]), groups[g]);
  }
  EXPECT_EQ(writer.statistics().message_count, 60u);
  EXPECT_EQ(writer.statistics().channel_message_counts.at(a), 40u);
  EXPECT_EQ(writer.statistics().channel_message_counts.at(b), 20u);
  EXPECT_EQ(writer.statistics().message_end_time, 39000u);
}

TEST(McapWriter, AnEmptyFileIsStillComplete) {
  std::string file;
  McapWriter writer([&](std::string_view bytes) { file.append(bytes); }, {});
  writer.Finish();
  EXPECT_EQ(file.substr(0, 8), kMagic);
  EXPECT_EQ(file.substr(file.size() - 8), kMagic);
  EXPECT_EQ(writer.statistics().chunk_count, 0u);
}

TEST(McapWriter, RefusesUnknownChannelsAndSchemas) {
  McapWriter writer([](std::string_view) {}, {});
  EXPECT_THROW(writer.AddChannel(3, "/x", "json"), std::invalid_argument);
  EXPECT_THROW(writer.AddMessage(0, 0, 0, "{}"), std::invalid_argument);
}

}  // namespace
}  // namespace wmrlab
