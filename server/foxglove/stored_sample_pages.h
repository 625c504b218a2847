#pragma once
// A stored run's samples read a page at a time, for the MCAP export and the Foxglove replay
// (server/foxglove/mcap_export.h, server/foxglove/foxglove_replay.h): each page is a few of the
// store's chunks of every planned channel (Store::ReadSeriesChunks' short reads, no snapshot held
// between pages), at most about `page_values` values (rows × channels) unless one store chunk of
// every channel is larger. Held at
// once: the columns of one page.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "server/storage/store.h"

namespace wmrlab {

class StoredSamplePages {
 public:
  // `plan`: Store::PlanSeries(run_id, ...). The store must outlive the pages.
  StoredSamplePages(Store& store, std::int64_t run_id, SeriesPlan plan, std::size_t page_values);

  const SeriesPlan& plan() const { return plan_; }
  bool more() const { return next_chunk_ < plan_.chunks.size(); }
  // Reads the next page and returns its rows (0 once nothing is left). StoreError when the
  // run's samples vanish or change meanwhile (deleted).
  std::size_t ReadNext();
  std::size_t rows() const { return rows_; }
  // Row `row` of the page read last, in plan().channels order, into `values` (resized).
  void Row(std::size_t row, std::vector<double>& values) const;
  // Bytes the page's columns hold.
  std::size_t held_bytes() const;

 private:
  Store& store_;
  std::int64_t run_id_;
  SeriesPlan plan_;
  std::size_t page_samples_;
  std::vector<std::vector<double>> columns_;
  std::size_t next_chunk_ = 0;
  std::size_t rows_ = 0;
};

}  // namespace wmrlab
