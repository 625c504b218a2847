#include "server/api/series_stream.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <functional>
#include <numeric>
#include <optional>
#include <span>

#include "server/api/api_routes.h"
#include "server/common/json_number.h"
#include "server/common/json_output.h"
#include "server/common/json_response.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

constexpr int kEventsPerPiece = 1000;

// "t,x,y": the series' channel names, comma-separated (the CSV header row, the f64 layout header).
std::string ChannelList(const std::vector<std::string>& channels) {
  std::string list;
  for (std::size_t c = 0; c < channels.size(); ++c) list += (c ? "," : "") + channels[c];
  return list;
}

// One CSV line per sample: shortest round-trip numbers, an empty cell for NaN/Inf.
void AppendCsvRows(std::string& out, const std::vector<std::vector<double>>& columns) {
  const std::size_t rows = columns.empty() ? 0 : columns.front().size();
  char number[32];
  for (std::size_t row = 0; row < rows; ++row) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (c) out += ',';
      const double value = columns[c][row];
      if (!std::isfinite(value)) continue;
      const auto result = std::to_chars(number, number + sizeof number, value);
      out.append(number, result.ptr);
    }
    out += '\n';
  }
}

void AppendRawDoubles(std::string& out, std::span<const double> values) {
  static_assert(std::endian::native == std::endian::little, "the f64 format is little-endian");
  const std::size_t offset = out.size();
  out.resize(offset + values.size() * sizeof(double));
  std::memcpy(out.data() + offset, values.data(), values.size() * sizeof(double));
}

// A plan's chunks in groups of at most `budget` samples (at least one chunk a group). Holds
// only a position, so that the producers holding it can move.
class ChunkGroups {
 public:
  explicit ChunkGroups(std::size_t budget) : budget_(std::max<std::size_t>(budget, 1)) {}
  bool done(const std::vector<SeriesChunkSpan>& spans) const { return next_ >= spans.size(); }
  void Restart() { next_ = 0; }
  std::span<const SeriesChunkSpan> Next(const std::vector<SeriesChunkSpan>& spans) {
    const std::size_t first = next_;
    std::size_t samples = 0;
    while (next_ < spans.size() && (next_ == first || samples + spans[next_].take <= budget_))
      samples += spans[next_++].take;
    return std::span<const SeriesChunkSpan>(spans).subspan(first, next_ - first);
  }

 private:
  std::size_t budget_;
  std::size_t next_ = 0;
};

// Channel after channel, each in pieces: the JSON series' "values", the f64 body, the export's
// "values". Between `prefix` and `suffix`, channel k opens with open(k), its values follow in
// `text` (JSON numbers) or raw doubles, and "]" closes it (JSON only).
class ColumnsProducer {
 public:
  ColumnsProducer(Store& store, std::int64_t run_id, SeriesPlan plan, std::vector<std::size_t> order, bool text,
                  std::string prefix, std::function<std::string(std::size_t)> open, std::string suffix,
                  std::size_t piece_values)
      : store_(store), run_id_(run_id), plan_(std::move(plan)), order_(std::move(order)), text_(text),
        prefix_(std::move(prefix)), open_(std::move(open)), suffix_(std::move(suffix)),
        groups_(piece_values) {}

  // Appends to `piece`; false once everything (suffix included) was appended before.
  bool Next(std::string& piece) {
    if (!started_) {
      piece += prefix_;
      started_ = true;
    }
    while (k_ < order_.size()) {
      if (!channel_open_) {
        if (open_) piece += open_(k_);
        channel_open_ = true;
        first_value_ = true;
        groups_.Restart();
      }
      if (!groups_.done(plan_.chunks)) {
        values_.clear();
        store_.ReadSeriesChunks(run_id_, plan_.channel_indices[order_[k_]], groups_.Next(plan_.chunks), values_);
        // Sized once for the worst case (AppendJsonNumberText writes in place), not grown by doubling.
        piece.reserve(piece.size() + values_.size() * (text_ ? kMaxJsonNumberChars + 1 : sizeof(double)));
        if (text_) AppendJsonNumberList(piece, values_, first_value_);
        else AppendRawDoubles(piece, values_);
        held_ = values_.capacity() * sizeof(double);
        return true;
      }
      if (text_) piece += ']';
      channel_open_ = false;
      ++k_;
    }
    if (finished_) return false;
    piece += suffix_;
    finished_ = true;
    return true;
  }
  std::size_t held_bytes() const { return held_; }

 private:
  Store& store_;
  std::int64_t run_id_;
  SeriesPlan plan_;
  std::vector<std::size_t> order_;  // positions in plan_.channels
  bool text_;
  std::string prefix_;
  std::function<std::string(std::size_t)> open_;
  std::string suffix_;
  ChunkGroups groups_;
  std::vector<double> values_;
  std::size_t k_ = 0;
  bool started_ = false, channel_open_ = false, first_value_ = true, finished_ = false;
  std::size_t held_ = 0;
};

class PeakCounting : public BodyProducer {
 public:
  std::size_t peak_bytes() const override { return peak_; }

 protected:
  void Note(std::size_t bytes) { peak_ = std::max(peak_, bytes); }

 private:
  std::size_t peak_ = 0;
};

class ColumnsBody final : public PeakCounting {
 public:
  explicit ColumnsBody(ColumnsProducer columns) : columns_(std::move(columns)) {}
  std::optional<std::string> Next() override {
    std::string piece;
    if (!columns_.Next(piece)) return std::nullopt;
    Note(columns_.held_bytes() + piece.capacity());
    return piece;
  }

 private:
  ColumnsProducer columns_;
};

// CSV: rows, so every channel of a few chunks at a time.
class CsvBody final : public PeakCounting {
 public:
  CsvBody(Store& store, std::int64_t run_id, SeriesPlan plan, std::size_t piece_values, std::string units_row)
      : store_(store), run_id_(run_id), plan_(std::move(plan)), units_row_(std::move(units_row)),
        groups_(piece_values / std::max<std::size_t>(plan_.channels.size(), 1)),
        columns_(plan_.channels.size()) {}

  std::optional<std::string> Next() override {
    std::string piece;
    if (!header_sent_) {
      piece = ChannelList(plan_.channels) + '\n' + units_row_;
      header_sent_ = true;
    }
    if (groups_.done(plan_.chunks)) {
      if (piece.empty()) return std::nullopt;
      return piece;
    }
    const auto group = groups_.Next(plan_.chunks);
    std::size_t held = 0;
    for (std::size_t c = 0; c < columns_.size(); ++c) {
      columns_[c].clear();
      store_.ReadSeriesChunks(run_id_, plan_.channel_indices[c], group, columns_[c]);
      held += columns_[c].capacity() * sizeof(double);
    }
    piece.reserve(piece.size() + columns_.size() * columns_.front().size() * 25);
    AppendCsvRows(piece, columns_);
    Note(held + piece.capacity());
    return piece;
  }

 private:
  Store& store_;
  std::int64_t run_id_;
  SeriesPlan plan_;
  std::string units_row_;  // "s,m,m\n" or empty
  ChunkGroups groups_;
  std::vector<std::vector<double>> columns_;
  bool header_sent_ = false;
};

// The export: events page by page, the run record, then the samples channel after channel in
// the order of their names (a JSON object's key order, as the document built in memory had it).
class ExportBody final : public PeakCounting {
 public:
  ExportBody(Store& store, RunRecord run, SeriesPlan plan, std::size_t piece_values)
      : store_(store), run_(std::move(run)), columns_(MakeColumns(store, run_.id, std::move(plan), piece_values)) {}

  std::optional<std::string> Next() override {
    std::string piece;
    if (phase_ == Phase::kEvents) {
      if (event_offset_ == 0) piece = "{\"events\":[";
      const auto events = store_.ListEvents(run_.id, std::nullopt, kEventsPerPiece, event_offset_);
      for (const auto& event : events) {
        if (event_offset_++ > 0) piece += ',';
        piece += SafeDump(json{{"id", event.id}, {"t", event.t}, {"kind", event.kind}, {"data", event.data}});
      }
      if (events.size() < static_cast<std::size_t>(kEventsPerPiece)) phase_ = Phase::kRun;
      Note(piece.capacity());
      return piece;
    }
    if (phase_ == Phase::kRun) {
      piece = "],\"run\":" + SafeDump(RunToJson(run_, true));
      phase_ = Phase::kSeries;
      Note(piece.capacity());
      return piece;
    }
    if (!columns_.Next(piece)) return std::nullopt;
    Note(columns_.held_bytes() + piece.capacity());
    return piece;
  }

 private:
  enum class Phase { kEvents, kRun, kSeries };

  static ColumnsProducer MakeColumns(Store& store, std::int64_t run_id, SeriesPlan plan, std::size_t piece_values) {
    std::vector<std::size_t> order(plan.channels.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return plan.channels[a] < plan.channels[b]; });
    std::vector<std::string> names;
    for (std::size_t k : order) names.push_back(plan.channels[k]);
    std::string prefix = ",\"series\":{\"channels\":" + SafeDump(json(plan.channels)) + ",\"values\":{";
    auto open = [names = std::move(names)](std::size_t k) {
      return std::string(k ? "," : "") + SafeDump(json(names[k])) + ":[";
    };
    return ColumnsProducer(store, run_id, std::move(plan), std::move(order), /*text=*/true, std::move(prefix),
                           std::move(open), "}}}", piece_values);
  }

  Store& store_;
  RunRecord run_;
  ColumnsProducer columns_;
  Phase phase_ = Phase::kEvents;
  int event_offset_ = 0;
};

// The CSV units row (after the names) when units were asked for, else "".
std::string UnitsRow(const std::vector<std::string>& units) { return units.empty() ? "" : ChannelList(units) + '\n'; }

std::string JsonSeriesPrefix(std::int64_t run_id, const std::vector<std::string>& channels, std::int64_t total,
                             std::size_t window, bool downsampled, const std::vector<std::string>& units) {
  return "{\"run_id\":" + std::to_string(run_id) + ",\"channels\":" + SafeDump(channels) +
         (units.empty() ? "" : ",\"units\":" + SafeDump(units)) +
         ",\"total_samples\":" + std::to_string(total) + ",\"window_samples\":" + std::to_string(window) +
         ",\"downsampled\":" + (downsampled ? "true" : "false") + ",\"downsampling\":" +
         (downsampled ? "\"minmax\"" : "\"none\"") + ",\"values\":{";
}

Response CsvHead() {
  Response response{http::status::ok, 11};
  response.set(http::field::content_type, "text/csv; charset=utf-8");
  return response;
}

Response Float64Head(const std::vector<std::string>& channels, std::size_t rows, std::int64_t total, bool downsampled) {
  Response response{http::status::ok, 11};
  response.set(http::field::content_type, "application/octet-stream");
  response.set("X-Wmrlab-Channels", ChannelList(channels));
  response.set("X-Wmrlab-Rows", std::to_string(rows));
  response.set("X-Wmrlab-Total-Samples", std::to_string(total));
  response.set("X-Wmrlab-Downsampled", downsampled ? "minmax" : "none");
  return response;
}

}  // namespace

Response SeriesResponse(std::int64_t run_id, const Series& series, SeriesFormat format,
                        const std::vector<std::string>& units) {
  const std::size_t rows = series.columns.empty() ? 0 : series.columns.front().size();
  Response response;
  std::string body;
  switch (format) {
    case SeriesFormat::kCsv:
      response = CsvHead();
      body = ChannelList(series.channels) + '\n' + UnitsRow(units);
      body.reserve(body.size() + rows * series.channels.size() * 12);
      AppendCsvRows(body, series.columns);
      break;
    case SeriesFormat::kFloat64:
      // Raw little-endian doubles, channel after channel: every value comes back bit for bit,
      // NaN and infinities included, and no number is formatted (most of a large JSON answer's cost).
      response = Float64Head(series.channels, rows, series.total_samples, series.downsampled);
      if (!units.empty()) response.set("X-Wmrlab-Units", ChannelList(units));
      body.reserve(rows * series.columns.size() * sizeof(double));
      for (const auto& column : series.columns) AppendRawDoubles(body, column);
      break;
    case SeriesFormat::kJson: {
      // Written directly rather than through a json DOM: to_chars into one string is several
      // times faster than building nodes.
      response = JsonTextResponse(http::status::ok, {});
      body = JsonSeriesPrefix(run_id, series.channels, series.total_samples, series.window_samples, series.downsampled,
                              units);
      for (std::size_t c = 0; c < series.channels.size(); ++c) {
        if (c) body += ',';
        body += SafeDump(json(series.channels[c]));
        body += ':';
        AppendJsonNumbers(body, series.columns[c]);
      }
      body += "}}";
      break;
    }
  }
  response.body() = std::move(body);
  response.prepare_payload();
  return response;
}

Series DownsampleSeries(Store& store, std::int64_t run_id, const SeriesPlan& plan, std::size_t max_points,
                        std::size_t piece_values) {
  Series series;
  series.channels = plan.channels;
  series.total_samples = plan.total_samples;
  series.window_samples = plan.window_samples;
  series.downsampled = true;
  series.columns.resize(plan.channels.size());
  const std::size_t n = plan.window_samples;
  const std::size_t buckets = max_points / 2;
  if (buckets == 0 || n <= max_points) throw StoreError("DownsampleSeries: nothing to downsample");
  std::vector<double> values;
  for (std::size_t k = 0; k < plan.channels.size(); ++k) {
    std::vector<double>& out = series.columns[k];
    out.reserve(2 * buckets);
    // Bucket b holds the window's samples [b n / buckets, (b + 1) n / buckets). For t (k == 0)
    // its first and last time; for the others its minimum and maximum, preferring finite
    // values, in the order they occur (Store::GetSeries's MinMaxIndices, one value at a time).
    std::size_t bucket = 0, index = 0;
    std::size_t bucket_end = n / buckets;
    double first_value = 0, lo_value = 0, hi_value = 0;
    std::size_t lo = 0, hi = 0;
    ChunkGroups groups(piece_values);
    while (!groups.done(plan.chunks)) {
      values.clear();
      store.ReadSeriesChunks(run_id, plan.channel_indices[k], groups.Next(plan.chunks), values);
      for (const double v : values) {
        if (index == bucket * n / buckets) {  // a bucket begins
          first_value = lo_value = hi_value = v;
          lo = hi = index;
        }
        if (!std::isnan(v) && (std::isnan(lo_value) || v < lo_value)) {
          lo_value = v;
          lo = index;
        }
        if (!std::isnan(v) && (std::isnan(hi_value) || v > hi_value)) {
          hi_value = v;
          hi = index;
        }
        if (++index == bucket_end) {  // the bucket ends with this sample
          if (k == 0) {
            out.push_back(first_value);
            out.push_back(v);
          } else {
            out.push_back(lo <= hi ? lo_value : hi_value);
            out.push_back(lo <= hi ? hi_value : lo_value);
          }
          ++bucket;
          bucket_end = (bucket + 1) * n / buckets;
        }
      }
    }
    if (index != n) throw StoreError("store: run " + std::to_string(run_id) + " changed while being read");
  }
  return series;
}

Response StreamedSeriesResponse(Store& store, std::int64_t run_id, SeriesPlan plan, SeriesFormat format,
                                std::size_t piece_values, const std::vector<std::string>& units) {
  if (format == SeriesFormat::kCsv)
    return StreamOrBuffer(CsvHead(),
                          std::make_shared<CsvBody>(store, run_id, std::move(plan), piece_values, UnitsRow(units)));
  std::vector<std::size_t> order(plan.channels.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  if (format == SeriesFormat::kFloat64) {
    Response head = Float64Head(plan.channels, plan.window_samples, plan.total_samples, false);
    if (!units.empty()) head.set("X-Wmrlab-Units", ChannelList(units));
    return StreamOrBuffer(std::move(head),
                          std::make_shared<ColumnsBody>(ColumnsProducer(store, run_id, std::move(plan), std::move(order),
                                                                        /*text=*/false, "", nullptr, "", piece_values)));
  }
  std::string prefix = JsonSeriesPrefix(run_id, plan.channels, plan.total_samples, plan.window_samples, false, units);
  auto open = [names = plan.channels](std::size_t k) {
    return std::string(k ? "," : "") + SafeDump(json(names[k])) + ":[";
  };
  Response head = JsonTextResponse(http::status::ok, {});
  return StreamOrBuffer(std::move(head),
                        std::make_shared<ColumnsBody>(ColumnsProducer(store, run_id, std::move(plan), std::move(order),
                                                                      /*text=*/true, std::move(prefix), std::move(open),
                                                                      "}}", piece_values)));
}

std::shared_ptr<BodyProducer> MakeExportProducer(Store& store, RunRecord run, SeriesPlan plan,
                                                 std::size_t piece_values) {
  return std::make_shared<ExportBody>(store, std::move(run), std::move(plan), piece_values);
}

}  // namespace wmrlab
