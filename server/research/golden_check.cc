#include "server/research/golden_check.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "server/common/json_output.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

Tolerance ParseTolerance(const json& value, const std::string& at, const Tolerance& defaults, ValidationIssues& issues) {
  Tolerance tolerance = defaults;
  if (!value.is_object()) {
    issues.Add(at, "must be an object {\"abs\", \"rel\", \"time\"}", &value);
    return tolerance;
  }
  for (const auto& [key, field] : value.items()) {
    double* target = key == "abs" ? &tolerance.abs : key == "rel" ? &tolerance.rel : key == "time" ? &tolerance.time : nullptr;
    if (!target) {
      issues.Add(at + "/" + PointerToken(key), "is not a known field (known: abs, rel, time)", &field);
      continue;
    }
    if (!field.is_number() || !std::isfinite(field.get<double>()) || field.get<double>() < 0) {
      issues.Add(at + "/" + key, "must be a finite number >= 0", &field);
      continue;
    }
    *target = field.get<double>();
  }
  return tolerance;
}

std::size_t ChannelIndex(const Series& series, const std::string& name) {
  const auto it = std::find(series.channels.begin(), series.channels.end(), name);
  return it == series.channels.end() ? series.channels.size() : static_cast<std::size_t>(it - series.channels.begin());
}

// Value of the baseline at `at` by linear interpolation; `cursor` advances monotonically.
double InterpolateAt(const std::vector<double>& t, const std::vector<double>& v, double at, std::size_t& cursor) {
  if (at <= t.front()) return v.front();
  if (at >= t.back()) return v.back();
  while (cursor + 1 < t.size() && t[cursor + 1] < at) ++cursor;
  const double t0 = t[cursor], t1 = t[cursor + 1];
  const double w = t1 > t0 ? (at - t0) / (t1 - t0) : 0.0;
  return v[cursor] + w * (v[cursor + 1] - v[cursor]);
}

json CheckChannel(const std::string& name, const Tolerance& tolerance, const Series& run, const Series& baseline) {
  json report = {{"channel", name}, {"pass", true}, {"compared", 0}, {"max_error", 0.0}, {"first_violation", nullptr},
                 {"tolerance", {{"abs", tolerance.abs}, {"rel", tolerance.rel}, {"time", tolerance.time}}}};
  const std::size_t rc = ChannelIndex(run, name), bc = ChannelIndex(baseline, name);
  if (rc == run.channels.size() || bc == baseline.channels.size()) {
    report["pass"] = false;
    report["first_violation"] = {{"reason", "missing"},
                                 {"t", nullptr},
                                 {"message", std::string(rc == run.channels.size() ? "the run" : "the baseline") +
                                                 " did not record this channel"}};
    return report;
  }
  const std::vector<double>& rt = run.columns.front();
  const std::vector<double>& rv = run.columns[rc];
  const std::vector<double>& bt = baseline.columns.front();
  const std::vector<double>& bv = baseline.columns[bc];
  if (bt.empty() || rt.empty()) {
    const bool both_empty = bt.empty() && rt.empty();
    report["pass"] = both_empty;
    if (!both_empty) report["first_violation"] = {{"reason", "ended"}, {"t", 0.0}, {"message", "one run has no samples"}};
    return report;
  }
  const double tau = tolerance.time;
  std::size_t lo_cursor = 0, hi_cursor = 0, inner = 0, compared = 0;
  double max_error = 0;
  auto violate = [&](double t, double value, double base, double allowed, const char* reason) {
    if (!report["first_violation"].is_null()) return;
    report["pass"] = false;
    // A non-finite sample is written as "NaN" / "Infinity" / "-Infinity" (server/common/json_output.h).
    const auto number = [](double x) { return std::isfinite(x) ? json(x) : json(std::string(NonFiniteText(x))); };
    report["first_violation"] = {{"reason", reason}, {"t", t}, {"value", number(value)}, {"baseline", number(base)},
                                 {"allowed", allowed}};
  };
  for (std::size_t i = 0; i < rt.size(); ++i) {
    const double t = rt[i], value = rv[i];
    if (t > bt.back() + tau + 1e-12) break;  // beyond the baseline's end: nothing to compare with
    ++compared;
    // Window [t - tau, t + tau] of the baseline: its interpolated ends and every sample inside.
    const double from = t - tau, to = t + tau;
    double lo = InterpolateAt(bt, bv, from, lo_cursor), hi = lo;
    const double end_value = InterpolateAt(bt, bv, to, hi_cursor);
    lo = std::min(lo, end_value);
    hi = std::max(hi, end_value);
    if (tau > 0) {
      while (inner < bt.size() && bt[inner] <= from) ++inner;
      for (std::size_t j = inner; j < bt.size() && bt[j] < to; ++j) {
        lo = std::min(lo, bv[j]);
        hi = std::max(hi, bv[j]);
      }
    }
    const double allowed = tolerance.abs + tolerance.rel * std::max(std::abs(lo), std::abs(hi));
    if (std::isnan(value) || std::isnan(lo) || std::isnan(hi)) {
      if (!(std::isnan(value) && std::isnan(lo))) violate(t, value, lo, allowed, "value");
      continue;
    }
    const double error = value < lo ? lo - value : value > hi ? value - hi : 0.0;
    max_error = std::max(max_error, error);
    if (error > allowed) violate(t, value, value < lo ? lo : hi, allowed, "value");
  }
  // A run that stops early (diverged, stopped) has not matched the baseline's remaining time.
  if (rt.back() + tau + 1e-9 < bt.back() && report["first_violation"].is_null()) {
    report["pass"] = false;
    report["first_violation"] = {{"reason", "ended"}, {"t", rt.back()}, {"baseline_end", bt.back()},
                                 {"message", "the run ended before the baseline did"}};
  }
  report["compared"] = compared;
  report["max_error"] = max_error;
  return report;
}

}  // namespace

bool IsWallClockChannel(const std::string& channel) { return channel == "solve_us"; }
bool IsWallClockMetric(const std::string& pointer) { return pointer.rfind("/solver/solve_us", 0) == 0; }

CheckSpec ParseCheckSpec(const json& body, ValidationIssues& issues) {
  CheckSpec spec;
  if (body.is_null()) return spec;
  if (!body.is_object()) {
    issues.Add("", "the body must be a JSON object", &body);
    return spec;
  }
  for (const auto& [key, value] : body.items()) {
    if (key == "baseline") {
      if (!value.is_number_integer() || value.get<std::int64_t>() < 1) issues.Add("/baseline", "must be a run id (integer >= 1)", &value);
      else spec.baseline = value.get<std::int64_t>();
    } else if (key == "default") {
      spec.defaults = ParseTolerance(value, "/default", Tolerance{}, issues);
    } else if (key == "only_listed") {
      if (!value.is_boolean()) issues.Add("/only_listed", "must be true or false", &value);
      else spec.only_listed = value.get<bool>();
    } else if (key != "channels" && key != "metrics") {
      issues.Add("/" + PointerToken(key), "is not a known field (known: baseline, default, channels, metrics, only_listed)",
                 &value);
    }
  }
  // channels/metrics after default: a listed entry starts from the default tolerance.
  for (const char* group : {"channels", "metrics"}) {
    if (!body.contains(group)) continue;
    const json& value = body[group];
    if (!value.is_object()) {
      issues.Add(std::string("/") + group, "must be an object of name -> {\"abs\", \"rel\", \"time\"}", &value);
      continue;
    }
    auto& target = std::string(group) == "channels" ? spec.channels : spec.metrics;
    for (const auto& [name, tolerance] : value.items())
      target[name] = ParseTolerance(tolerance, std::string("/") + group + "/" + PointerToken(name), spec.defaults, issues);
  }
  return spec;
}

std::vector<std::string> CheckedChannels(const CheckSpec& spec, const RunRecord& run, const RunRecord& baseline) {
  std::vector<std::string> channels;
  for (const auto& [name, tolerance] : spec.channels) channels.push_back(name);
  if (spec.only_listed) return channels;
  const std::set<std::string> in_run(run.channels.begin(), run.channels.end());
  for (const std::string& name : baseline.channels)
    if (name != "t" && in_run.count(name) && !IsWallClockChannel(name) && !spec.channels.count(name)) channels.push_back(name);
  return channels;
}

json CheckRun(const CheckSpec& spec, const RunRecord& run, const Series& run_series, const RunRecord& baseline,
              const Series& baseline_series) {
  json channels = json::array(), failed_channels = json::array();
  for (const std::string& name : CheckedChannels(spec, run, baseline)) {
    const auto listed = spec.channels.find(name);
    json report = CheckChannel(name, listed == spec.channels.end() ? spec.defaults : listed->second, run_series,
                               baseline_series);
    if (!report["pass"].get<bool>()) failed_channels.push_back(name);
    channels.push_back(std::move(report));
  }

  json metrics = json::array(), failed_metrics = json::array();
  const json run_metrics = run.metrics.is_object() ? run.metrics.flatten() : json::object();
  const json base_metrics = baseline.metrics.is_object() ? baseline.metrics.flatten() : json::object();
  std::vector<std::string> pointers;
  for (const auto& [pointer, tolerance] : spec.metrics) pointers.push_back(pointer);
  if (!spec.only_listed)
    for (const auto& [pointer, value] : base_metrics.items())
      if ((StoredNumber(value) || value.is_null()) && !IsWallClockMetric(pointer) && !spec.metrics.count(pointer))
        pointers.push_back(pointer);
  for (const std::string& pointer : pointers) {
    const auto listed = spec.metrics.find(pointer);
    const Tolerance tolerance = listed == spec.metrics.end() ? spec.defaults : listed->second;
    const json value = run_metrics.contains(pointer) ? run_metrics[pointer] : json(nullptr);
    const json base = base_metrics.contains(pointer) ? base_metrics[pointer] : json(nullptr);
    bool pass = false;
    double allowed = tolerance.abs;
    // Stored metrics hold a non-finite value as "NaN" / "Infinity" / "-Infinity" (older stores:
    // null); two non-finite values agree when they are the same kind.
    const std::optional<double> v = StoredNumber(value), b = StoredNumber(base);
    if (v && b && std::isfinite(*v) && std::isfinite(*b)) {
      allowed = tolerance.abs + tolerance.rel * std::abs(*b);
      pass = std::abs(*v - *b) <= allowed;
    } else if (v && b) {
      pass = !std::isfinite(*v) && !std::isfinite(*b) && (std::isnan(*v) ? std::isnan(*b) : *v == *b);
    } else {
      pass = !v && !b && value.is_null() && base.is_null();  // both absent (or null in an older store)
    }
    if (!pass) failed_metrics.push_back(pointer);
    metrics.push_back({{"pointer", pointer}, {"pass", pass}, {"value", value}, {"baseline", base}, {"allowed", allowed}});
  }
  const bool pass = failed_channels.empty() && failed_metrics.empty();
  return {{"pass", pass},
          {"run_id", run.id},
          {"baseline", baseline.id},
          {"channels", std::move(channels)},
          {"metrics", std::move(metrics)},
          {"failed_channels", std::move(failed_channels)},
          {"failed_metrics", std::move(failed_metrics)}};
}

}  // namespace wmrlab
