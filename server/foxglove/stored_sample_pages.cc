#include "server/foxglove/stored_sample_pages.h"

#include <algorithm>
#include <string>

namespace wmrlab {

StoredSamplePages::StoredSamplePages(Store& store, std::int64_t run_id, SeriesPlan plan, std::size_t page_values)
    : store_(store), run_id_(run_id), plan_(std::move(plan)),
      page_samples_(std::max<std::size_t>(1, page_values / std::max<std::size_t>(1, plan_.channels.size()))),
      columns_(plan_.channels.size()) {}

std::size_t StoredSamplePages::ReadNext() {
  const std::size_t first = next_chunk_;
  std::size_t samples = 0;
  while (next_chunk_ < plan_.chunks.size() &&
         (next_chunk_ == first || samples + plan_.chunks[next_chunk_].take <= page_samples_))
    samples += plan_.chunks[next_chunk_++].take;
  const auto group = std::span<const SeriesChunkSpan>(plan_.chunks).subspan(first, next_chunk_ - first);
  for (std::size_t c = 0; c < columns_.size(); ++c) {
    columns_[c].clear();
    if (!group.empty()) store_.ReadSeriesChunks(run_id_, plan_.channel_indices[c], group, columns_[c]);
    if (columns_[c].size() != samples)
      throw StoreError("run " + std::to_string(run_id_) + ": a channel's samples changed while they were read");
  }
  rows_ = samples;
  return rows_;
}

void StoredSamplePages::Row(std::size_t row, std::vector<double>& values) const {
  values.resize(columns_.size());
  for (std::size_t c = 0; c < columns_.size(); ++c) values[c] = columns_[c][row];
}

std::size_t StoredSamplePages::held_bytes() const {
  std::size_t held = 0;
  for (const auto& column : columns_) held += column.capacity() * sizeof(double);
  return held;
}

}  // namespace wmrlab
