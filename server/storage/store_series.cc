// Store's sample reads: whole series (trimmed to a time window, min/max-downsampled), and the
// plan and chunk reads that stream a series without holding it (server/api/series_stream.h).

#include <algorithm>
#include <cmath>
#include <cstring>

#include "server/storage/store.h"
#include "server/storage/store_read_lease.h"
#include "server/storage/stored_json.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// Appends the doubles of `blob` (count values) to `out`.
void AppendDoubles(std::span<const std::byte> blob, std::int64_t count, std::vector<double>& out,
                   std::int64_t run_id, int channel) {
  const std::size_t expected = static_cast<std::size_t>(count) * sizeof(double);
  if (blob.size() != expected)
    throw StoreError("store: run " + std::to_string(run_id) + " channel " + std::to_string(channel) +
                     " has a chunk of " + std::to_string(blob.size()) + " bytes, expected " +
                     std::to_string(expected));
  const std::size_t offset = out.size();
  out.resize(offset + static_cast<std::size_t>(count));
  std::memcpy(out.data() + offset, blob.data(), expected);
}

// Chooses, within [begin, end), the index of the minimum and of the maximum of `column`,
// preferring finite values (NaN only if the bucket holds nothing else).
std::pair<std::size_t, std::size_t> MinMaxIndices(const std::vector<double>& column, std::size_t begin,
                                                  std::size_t end) {
  std::size_t lo = begin, hi = begin;
  for (std::size_t i = begin; i < end; ++i) {
    const double v = column[i];
    if (std::isnan(v)) continue;
    if (std::isnan(column[lo]) || v < column[lo]) lo = i;
    if (std::isnan(column[hi]) || v > column[hi]) hi = i;
  }
  return {lo, hi};
}

}  // namespace

UnknownChannelError::UnknownChannelError(std::string channel, std::vector<std::string> available)
    : StoreError("no channel \"" + channel + "\""), channel_(std::move(channel)), available_(std::move(available)) {}

namespace {

// A series' channels resolved against the run's layout: "t" (index 0 by the sink contract)
// first, then those asked for (all when none), each once.
struct ResolvedChannels {
  std::vector<std::string> names;
  std::vector<int> indices;
  std::int64_t total_samples = 0;
  bool started = false;  // the run has a layout (it has begun recording)
};

std::optional<ResolvedChannels> ResolveSeriesChannels(Database& db, std::int64_t run_id,
                                                      const std::vector<std::string>& asked) {
  Statement run(db, "SELECT channels, sample_count FROM runs WHERE id = ?1");
  run.Bind(1, run_id);
  if (!run.Step()) return std::nullopt;
  std::vector<std::string> layout;
  const json channels_json = ParseStored(run.OptionalText(0));
  if (channels_json.is_array())
    for (const auto& name : channels_json) layout.push_back(name.is_string() ? name.get<std::string>() : "");

  ResolvedChannels resolved;
  resolved.total_samples = run.Integer(1);
  resolved.started = !layout.empty();
  resolved.indices = {0};
  resolved.names.push_back(layout.empty() ? "t" : layout[0]);
  const std::vector<std::string>& wanted = asked.empty() ? layout : asked;
  for (const auto& name : wanted) {
    auto it = std::find(layout.begin(), layout.end(), name);
    if (it == layout.end()) throw UnknownChannelError(name, layout);
    const int index = static_cast<int>(it - layout.begin());
    if (std::find(resolved.indices.begin(), resolved.indices.end(), index) != resolved.indices.end()) continue;
    resolved.indices.push_back(index);
    resolved.names.push_back(name);
  }
  return resolved;
}

}  // namespace

namespace {

// GetSeries and PlanSeries inside one read snapshot.
std::optional<Series> SeriesIn(Database& db, std::int64_t run_id, const SeriesQuery& query) {
  auto resolved = ResolveSeriesChannels(db, run_id, query.channels);
  if (!resolved) return std::nullopt;
  Series series;
  series.total_samples = resolved->total_samples;
  series.channels = std::move(resolved->names);
  const std::vector<int> indices = std::move(resolved->indices);
  series.columns.resize(indices.size());
  if (!resolved->started) return series;  // not started: no samples

  // Chunks overlapping the window, judged by their t range; then samples trimmed exactly.
  const double t_from = query.t_from.value_or(-HUGE_VAL);
  const double t_to = query.t_to.value_or(HUGE_VAL);
  Statement read(db, R"sql(
    SELECT count, data FROM samples
    WHERE run_id = ?1 AND channel = ?2 AND t_last >= ?3 AND t_first <= ?4
    ORDER BY chunk)sql");
  for (std::size_t k = 0; k < indices.size(); ++k) {
    if (k > 0) read.Reset();
    read.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(indices[k])).Bind(3, t_from).Bind(4, t_to);
    while (read.Step()) AppendDoubles(read.Blob(1), read.Integer(0), series.columns[k], run_id, indices[k]);
    if (series.columns[k].size() != series.columns[0].size())
      throw StoreError("store: run " + std::to_string(run_id) + " channel " + series.channels[k] +
                       " has a different sample count than t");
  }

  // Exact trim on t (t increases with seq).
  const std::vector<double>& t = series.columns[0];
  const auto begin = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), t_from) - t.begin());
  const auto end = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t_to) - t.begin());
  if (begin > 0 || end < t.size()) {
    for (auto& column : series.columns) {
      column.erase(column.begin() + static_cast<std::ptrdiff_t>(end), column.end());
      column.erase(column.begin(), column.begin() + static_cast<std::ptrdiff_t>(begin));
    }
  }
  const std::size_t n = series.columns[0].size();
  series.window_samples = n;

  if (query.max_points && n > *query.max_points) {
    const std::size_t buckets = *query.max_points / 2;
    std::vector<std::vector<double>> reduced(series.columns.size());
    for (auto& column : reduced) column.reserve(2 * buckets);
    for (std::size_t b = 0; b < buckets; ++b) {
      // n > max_points >= 2 * buckets, so every bucket holds at least two samples.
      const std::size_t first = b * n / buckets;
      const std::size_t last = (b + 1) * n / buckets;  // exclusive
      reduced[0].push_back(series.columns[0][first]);
      reduced[0].push_back(series.columns[0][last - 1]);
      for (std::size_t c = 1; c < series.columns.size(); ++c) {
        const auto [lo, hi] = MinMaxIndices(series.columns[c], first, last);
        reduced[c].push_back(series.columns[c][std::min(lo, hi)]);
        reduced[c].push_back(series.columns[c][std::max(lo, hi)]);
      }
    }
    series.columns = std::move(reduced);
    series.downsampled = true;
  }
  return series;
}

std::optional<SeriesPlan> PlanIn(Database& db, std::int64_t run_id, const SeriesQuery& query) {
  auto resolved = ResolveSeriesChannels(db, run_id, query.channels);
  if (!resolved) return std::nullopt;
  SeriesPlan plan;
  plan.channels = std::move(resolved->names);
  plan.channel_indices = std::move(resolved->indices);
  plan.total_samples = resolved->total_samples;
  if (!resolved->started) return plan;

  // The chunks overlapping the window as GetSeries selects them; a boundary chunk (one that
  // reaches outside the window) is trimmed exactly on its t values, as GetSeries trims.
  const double t_from = query.t_from.value_or(-HUGE_VAL);
  const double t_to = query.t_to.value_or(HUGE_VAL);
  Statement index(db, R"sql(
    SELECT chunk, count, t_first, t_last FROM samples
    WHERE run_id = ?1 AND channel = ?2 AND t_last >= ?3 AND t_first <= ?4
    ORDER BY chunk)sql");
  index.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(plan.channel_indices[0])).Bind(3, t_from).Bind(4, t_to);
  Statement boundary(db, "SELECT count, data FROM samples WHERE run_id = ?1 AND channel = ?2 AND chunk = ?3");
  std::vector<double> t;
  while (index.Step()) {
    SeriesChunkSpan span{index.Integer(0), 0, static_cast<std::size_t>(index.Integer(1))};
    if (index.Real(2) < t_from || index.Real(3) > t_to) {
      boundary.Reset();
      boundary.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(plan.channel_indices[0])).Bind(3, span.chunk);
      if (!boundary.Step()) continue;
      t.clear();
      AppendDoubles(boundary.Blob(1), boundary.Integer(0), t, run_id, plan.channel_indices[0]);
      const auto begin = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), t_from) - t.begin());
      const auto end = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t_to) - t.begin());
      span.skip = begin;
      span.take = end > begin ? end - begin : 0;
    }
    if (span.take == 0) continue;
    plan.window_samples += span.take;
    plan.chunks.push_back(span);
  }
  return plan;
}

}  // namespace

std::optional<Series> Store::GetSeries(std::int64_t run_id, const SeriesQuery& query) {
  if (query.max_points && *query.max_points < 2) throw StoreError("max_points must be at least 2");
  std::optional<Series> found;
  Read([&](Database& db) { found = SeriesIn(db, run_id, query); });
  return found;
}

std::optional<SeriesPlan> Store::PlanSeries(std::int64_t run_id, const SeriesQuery& query) {
  std::optional<SeriesPlan> found;
  Read([&](Database& db) { found = PlanIn(db, run_id, query); });
  return found;
}

void Store::ReadSeriesChunks(std::int64_t run_id, int channel_index, std::span<const SeriesChunkSpan> spans,
                             std::vector<double>& out) {
  if (spans.empty()) return;
  auto lease = AcquireReader();
  Database& db = *lease;
  Statement read(db, R"sql(
    SELECT chunk, count, data FROM samples
    WHERE run_id = ?1 AND channel = ?2 AND chunk BETWEEN ?3 AND ?4
    ORDER BY chunk)sql");
  read.Bind(1, run_id).Bind(2, static_cast<std::int64_t>(channel_index)).Bind(3, spans.front().chunk)
      .Bind(4, spans.back().chunk);
  std::size_t next = 0;
  std::vector<double> values;
  auto changed = [&] {
    return StoreError("store: run " + std::to_string(run_id) + " channel " + std::to_string(channel_index) +
                      " changed while being read (deleted?)");
  };
  while (next < spans.size() && read.Step()) {
    const std::int64_t chunk = read.Integer(0);
    if (chunk < spans[next].chunk) continue;  // outside the window (a boundary chunk with nothing inside)
    if (chunk > spans[next].chunk) throw changed();
    values.clear();
    AppendDoubles(read.Blob(2), read.Integer(1), values, run_id, channel_index);
    const SeriesChunkSpan& span = spans[next];
    if (values.size() < span.skip + span.take) throw changed();
    out.insert(out.end(), values.begin() + static_cast<std::ptrdiff_t>(span.skip),
               values.begin() + static_cast<std::ptrdiff_t>(span.skip + span.take));
    ++next;
  }
  if (next < spans.size()) throw changed();
}

}  // namespace wmrlab
