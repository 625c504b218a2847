#include "server/foxglove/mcap_writer.h"

#include <algorithm>
#include <array>
#include <limits>
#include <stdexcept>

namespace wmrlab {
namespace {

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

std::array<std::uint32_t, 256> MakeCrcTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1u) ? 0xedb88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

// Little-endian fields, as the specification's Serialization section says.
void U8(std::string& out, std::uint8_t value) { out.push_back(static_cast<char>(value)); }
void U16(std::string& out, std::uint16_t value) {
  for (int i = 0; i < 2; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xffu));
}
void U32(std::string& out, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xffu));
}
void U64(std::string& out, std::uint64_t value) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xffu));
}
std::uint32_t Length32(std::size_t size, const char* what) {
  if (size > std::numeric_limits<std::uint32_t>::max()) throw std::length_error(std::string("MCAP: ") + what + " over 4 GiB");
  return static_cast<std::uint32_t>(size);
}
void String(std::string& out, std::string_view value) {
  U32(out, Length32(value.size(), "a string"));
  out.append(value);
}
void StringMap(std::string& out, const std::map<std::string, std::string>& map) {
  std::string body;
  for (const auto& [key, value] : map) {
    String(body, key);
    String(body, value);
  }
  U32(out, Length32(body.size(), "a map"));
  out += body;
}

// A Map<uint16, uint64> (channel id to a count or an offset) from (key, value) pairs.
template <class Pairs>
void ChannelMap(std::string& out, const Pairs& pairs, const char* what) {
  std::string body;
  for (const auto& [channel, value] : pairs) {
    U16(body, channel);
    U64(body, value);
  }
  U32(out, Length32(body.size(), what));
  out += body;
}

}  // namespace

void Crc32::Update(std::string_view bytes) {
  static const std::array<std::uint32_t, 256> table = MakeCrcTable();
  std::uint32_t c = state_;
  for (const char ch : bytes) c = table[(c ^ static_cast<std::uint8_t>(ch)) & 0xffu] ^ (c >> 8);
  state_ = c;
}

std::uint32_t Crc32::Of(std::string_view bytes) {
  Crc32 crc;
  crc.Update(bytes);
  return crc.value();
}

McapWriter::McapWriter(Sink sink, Options options) : sink_(std::move(sink)), options_(std::move(options)) {
  Emit(kMagic, true);
  std::string body;
  String(body, options_.profile);
  String(body, options_.library);
  EmitRecord(kHeader, body, true);
}

void McapWriter::Emit(std::string_view bytes, bool data_section) {
  if (data_section) data_crc_.Update(bytes);
  position_ += bytes.size();
  sink_(bytes);
}

void McapWriter::EmitRecord(std::uint8_t opcode, std::string_view body, bool data_section) {
  std::string head;
  U8(head, opcode);
  U64(head, body.size());
  Emit(head, data_section);
  Emit(body, data_section);
}

void McapWriter::RequireOpen() const {
  if (finished_) throw std::logic_error("McapWriter: used after Finish");
}

std::uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding, std::string_view data) {
  RequireOpen();
  if (schema_records_.size() >= 0xfffeu) throw std::length_error("MCAP: too many schemas");
  CloseChunk();
  const auto id = static_cast<std::uint16_t>(schema_records_.size() + 1);  // 0 means "no schema"
  std::string body;
  U16(body, id);
  String(body, name);
  String(body, encoding);
  U32(body, Length32(data.size(), "a schema"));
  body.append(data);
  EmitRecord(kSchema, body, true);
  schema_records_.push_back(std::move(body));
  return id;
}

std::uint16_t McapWriter::AddChannel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                                     const std::map<std::string, std::string>& metadata) {
  RequireOpen();
  if (schema_id > schema_records_.size()) throw std::invalid_argument("MCAP: channel " + topic + " names an unknown schema");
  if (channel_records_.size() >= 0xffffu) throw std::length_error("MCAP: too many channels");
  CloseChunk();
  const auto id = static_cast<std::uint16_t>(channel_records_.size());
  std::string body;
  U16(body, id);
  U16(body, schema_id);
  String(body, topic);
  String(body, message_encoding);
  StringMap(body, metadata);
  EmitRecord(kChannel, body, true);
  channel_records_.push_back(std::move(body));
  channel_sequence_.push_back(0);
  return id;
}

void McapWriter::AddMetadata(const std::string& name, const std::map<std::string, std::string>& metadata) {
  RequireOpen();
  CloseChunk();
  std::string body;
  String(body, name);
  StringMap(body, metadata);
  metadata_index_.push_back({position_, 1 + 8 + body.size(), name});
  EmitRecord(kMetadata, body, true);
  ++statistics_.metadata_count;
}

void McapWriter::AddMessage(std::uint16_t channel_id, std::uint64_t log_time, std::uint64_t publish_time, std::string_view data) {
  RequireOpen();
  if (channel_id >= channel_records_.size()) throw std::invalid_argument("MCAP: a message on an unknown channel");
  if (chunk_.empty()) chunk_start_time_ = chunk_end_time_ = log_time;
  chunk_start_time_ = std::min(chunk_start_time_, log_time);
  chunk_end_time_ = std::max(chunk_end_time_, log_time);
  chunk_message_index_[channel_id].emplace_back(log_time, chunk_.size());
  ++chunk_index_entries_;
  U8(chunk_, kMessage);
  U64(chunk_, 2 + 4 + 8 + 8 + data.size());
  U16(chunk_, channel_id);
  U32(chunk_, channel_sequence_[channel_id]++);
  U64(chunk_, log_time);
  U64(chunk_, publish_time);
  chunk_.append(data);

  if (statistics_.message_count == 0) statistics_.message_start_time = statistics_.message_end_time = log_time;
  statistics_.message_start_time = std::min(statistics_.message_start_time, log_time);
  statistics_.message_end_time = std::max(statistics_.message_end_time, log_time);
  ++statistics_.message_count;
  ++statistics_.channel_message_counts[channel_id];
  peak_chunk_bytes_ = std::max(peak_chunk_bytes_, chunk_.size() + 16 * chunk_index_entries_);
  if (chunk_.size() >= options_.chunk_bytes) CloseChunk();
}

void McapWriter::CloseChunk() {
  if (chunk_.empty()) return;
  ChunkIndexEntry entry;
  entry.start_time = chunk_start_time_;
  entry.end_time = chunk_end_time_;
  entry.offset = position_;
  entry.records_size = chunk_.size();
  std::string& body = scratch_;
  body.clear();
  U64(body, chunk_start_time_);
  U64(body, chunk_end_time_);
  U64(body, chunk_.size());
  U32(body, Crc32::Of(chunk_));
  String(body, "");  // no compression
  U64(body, chunk_.size());
  std::string head;
  U8(head, kChunk);
  U64(head, body.size() + chunk_.size());
  Emit(head, true);
  Emit(body, true);
  Emit(chunk_, true);
  entry.length = position_ - entry.offset;

  const std::uint64_t index_start = position_;
  for (const auto& [channel, entries] : chunk_message_index_) {
    entry.message_index_offsets.emplace_back(channel, position_);
    body.clear();
    U16(body, channel);
    U32(body, Length32(entries.size() * 16, "a message index"));
    for (const auto& [time, offset] : entries) {
      U64(body, time);
      U64(body, offset);
    }
    EmitRecord(kMessageIndex, body, true);
  }
  entry.message_index_length = position_ - index_start;
  chunk_index_.push_back(std::move(entry));
  ++statistics_.chunk_count;
  chunk_.clear();
  chunk_message_index_.clear();
  chunk_index_entries_ = 0;
}

void McapWriter::Finish() {
  RequireOpen();
  CloseChunk();
  {
    std::string body;
    U32(body, data_crc_.value());
    EmitRecord(kDataEnd, body, false);
  }
  finished_ = true;

  // The summary section, grouped by opcode, each group's place noted for its Summary Offset.
  const std::uint64_t summary_start = position_;
  Crc32 summary_crc;
  struct Group {
    std::uint8_t opcode;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  // Every record from here to the footer counts in the summary CRC.
  auto emit_summary = [&](std::uint8_t opcode, const std::string& body) {
    std::string head;
    U8(head, opcode);
    U64(head, body.size());
    summary_crc.Update(head);
    summary_crc.Update(body);
    Emit(head, false);
    Emit(body, false);
  };
  auto summary_record = [&](std::uint8_t opcode, const std::string& body) {
    if (groups.empty() || groups.back().opcode != opcode) groups.push_back({opcode, position_, 0});
    emit_summary(opcode, body);
    groups.back().length = position_ - groups.back().start;
  };
  for (const auto& body : schema_records_) summary_record(kSchema, body);
  for (const auto& body : channel_records_) summary_record(kChannel, body);
  {
    std::string body;
    U64(body, statistics_.message_count);
    U16(body, static_cast<std::uint16_t>(schema_records_.size()));
    U32(body, static_cast<std::uint32_t>(channel_records_.size()));
    U32(body, 0);  // attachments
    U32(body, statistics_.metadata_count);
    U32(body, statistics_.chunk_count);
    U64(body, statistics_.message_start_time);
    U64(body, statistics_.message_end_time);
    ChannelMap(body, statistics_.channel_message_counts, "the message counts");
    summary_record(kStatistics, body);
  }
  for (const auto& entry : chunk_index_) {
    std::string body;
    U64(body, entry.start_time);
    U64(body, entry.end_time);
    U64(body, entry.offset);
    U64(body, entry.length);
    ChannelMap(body, entry.message_index_offsets, "the message index offsets");
    U64(body, entry.message_index_length);
    String(body, "");
    U64(body, entry.records_size);  // compressed size = uncompressed size: no compression
    U64(body, entry.records_size);
    summary_record(kChunkIndex, body);
  }
  for (const auto& entry : metadata_index_) {
    std::string body;
    U64(body, entry.offset);
    U64(body, entry.length);
    String(body, entry.name);
    summary_record(kMetadataIndex, body);
  }

  const std::uint64_t summary_offset_start = position_;
  for (const auto& group : groups) {
    std::string body;
    U8(body, group.opcode);
    U64(body, group.start);
    U64(body, group.length);
    emit_summary(kSummaryOffset, body);
  }

  std::string footer;
  U8(footer, kFooter);
  U64(footer, 8 + 8 + 4);
  U64(footer, summary_start);
  U64(footer, summary_offset_start);
  summary_crc.Update(footer);
  U32(footer, summary_crc.value());
  Emit(footer, false);
  Emit(kMagic, false);
}

}  // namespace wmrlab
