#pragma once
// An MCAP writer (specification: github.com/foxglove/mcap, docs/specification/README.md), our own,
// record by record: magic, Header, the Schema, Channel and Metadata records in the data section,
// Message records gathered into Chunks (each followed by its Message Index records), Data End
// with the data section's CRC, then the Summary section (Schema and Channel copies, Statistics,
// Chunk Index, Metadata Index records, grouped by opcode), the Summary Offset records, the Footer
// with the summary CRC, and the closing magic. Chunks carry their records' CRC.
//
// Compression: none (the "" compression of the specification). zstd and lz4, the formats readers
// know, are not among the project's dependencies, and no other format is readable by them.
//
// Streamed: every byte leaves through the sink as soon as a record (or a whole chunk) is complete.
// What is held is one open chunk (about chunk_bytes) with its message index entries, plus the
// summary's entries, which grow with the number of chunks, channels and metadata records only.
//
// Use: AddSchema / AddChannel / AddMetadata before the messages that need them (each closes an
// open chunk first, so they stay outside chunks), AddMessage in log-time order per channel,
// Finish once. Any call after Finish is a std::logic_error.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace wmrlab {

// CRC-32 (ISO-HDLC, the zlib/PNG one MCAP names), updated piece by piece.
class Crc32 {
 public:
  void Update(std::string_view bytes);
  std::uint32_t value() const { return ~state_; }
  static std::uint32_t Of(std::string_view bytes);

 private:
  std::uint32_t state_ = 0xffffffffu;
};

struct McapStatistics {
  std::uint64_t message_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint64_t message_start_time = 0, message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

class McapWriter {
 public:
  using Sink = std::function<void(std::string_view bytes)>;
  struct Options {
    std::size_t chunk_bytes = std::size_t{256} << 10;  // a chunk is closed once its records reach this
    std::string profile;                             // "" = none of the well-known profiles
    std::string library = "wmrlab";
  };

  // Writes the magic and the Header at once.
  McapWriter(Sink sink, Options options);

  std::uint16_t AddSchema(const std::string& name, const std::string& encoding, std::string_view data);
  std::uint16_t AddChannel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                           const std::map<std::string, std::string>& metadata = {});
  void AddMetadata(const std::string& name, const std::map<std::string, std::string>& metadata);
  // The record's sequence is the channel's count of messages before it (0, 1, 2, ...).
  void AddMessage(std::uint16_t channel_id, std::uint64_t log_time, std::uint64_t publish_time, std::string_view data);
  void Finish();

  const McapStatistics& statistics() const { return statistics_; }
  std::uint64_t bytes_written() const { return position_; }
  // The most bytes the open chunk and its index entries held at once.
  std::size_t peak_chunk_bytes() const { return peak_chunk_bytes_; }

 private:
  struct ChunkIndexEntry {
    std::uint64_t start_time = 0, end_time = 0, offset = 0, length = 0;
    std::vector<std::pair<std::uint16_t, std::uint64_t>> message_index_offsets;
    std::uint64_t message_index_length = 0, records_size = 0;
  };
  struct MetadataIndexEntry {
    std::uint64_t offset = 0, length = 0;
    std::string name;
  };

  void Emit(std::string_view bytes, bool data_section);
  void EmitRecord(std::uint8_t opcode, std::string_view body, bool data_section);
  void CloseChunk();
  void RequireOpen() const;

  Sink sink_;
  Options options_;
  std::uint64_t position_ = 0;
  Crc32 data_crc_;
  bool finished_ = false;

  std::vector<std::string> schema_records_;   // bodies, for the summary copies
  std::vector<std::string> channel_records_;
  std::vector<std::uint32_t> channel_sequence_;
  std::vector<ChunkIndexEntry> chunk_index_;
  std::vector<MetadataIndexEntry> metadata_index_;
  McapStatistics statistics_;

  // The open chunk: its records, their times, and per channel the (log time, offset) entries.
  std::string chunk_;
  std::uint64_t chunk_start_time_ = 0, chunk_end_time_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_message_index_;
  std::size_t chunk_index_entries_ = 0;
  std::size_t peak_chunk_bytes_ = 0;
  std::string scratch_;
};

}  // namespace wmrlab
