#include "server/research/compare.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "server/common/csv_cell.h"
#include "server/common/json_output.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// Scenario leaves that are experiment parameters (plot axes), as opposed to text and layout.
bool IsParameterPointer(const std::string& pointer) {
  for (const char* prefix : {"/plant/params", "/controller/params", "/reference/params", "/disturbances/",
                             "/sensor_noise/"})
    if (pointer.rfind(prefix, 0) == 0) return true;
  return pointer == "/seed" || pointer == "/duration" || pointer == "/dt";
}

bool IsNumber(const json& value) { return value.is_number() && std::isfinite(value.get<double>()); }

// A metric's cell: the finite number, "NaN" / "Infinity" / "-Infinity" for a value that is not
// finite (stored as such, server/common/json_output.h), null only when the run has no such metric.
json MetricCell(const json& value) {
  const std::optional<double> number = StoredNumber(value);
  if (!number) return nullptr;
  if (std::isfinite(*number)) return value;
  return std::string(NonFiniteText(*number));
}

std::string Number(double value) {
  char text[32];
  const auto result = std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

std::string CsvCell(const json& value) {
  if (value.is_null()) return "";
  if (value.is_number()) return Number(value.get<double>());
  return CsvTextCell(value.is_string() ? value.get<std::string>() : value.dump());
}

std::string LatexEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '_': out += "\\_"; break;
      case '%': out += "\\%"; break;
      case '&': out += "\\&"; break;
      case '#': out += "\\#"; break;
      case '$': out += "\\$"; break;
      case '{': out += "\\{"; break;
      case '}': out += "\\}"; break;
      case '~': out += "\\textasciitilde{}"; break;
      case '^': out += "\\textasciicircum{}"; break;
      case '\\': out += "\\textbackslash{}"; break;
      default: out += c;
    }
  }
  return out;
}

// Four significant digits, the precision a paper table shows.
std::string Significant(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}

// The last two tokens of a pointer, e.g. /errors/position/itae -> position itae.
std::string ShortName(const std::string& pointer) {
  const std::size_t last = pointer.rfind('/');
  if (last == std::string::npos || last == 0) return pointer;
  const std::size_t before = pointer.rfind('/', last - 1);
  return pointer.substr(before + 1, last - before - 1) + " " + pointer.substr(last + 1);
}

// Linear interpolation of (t, v) at time `at`; NaN outside [t.front(), t.back()].
double Interpolate(const std::vector<double>& t, const std::vector<double>& v, double at, std::size_t& cursor) {
  if (t.empty() || at < t.front() || at > t.back()) return std::nan("");
  while (cursor + 1 < t.size() && t[cursor + 1] < at) ++cursor;
  if (cursor + 1 >= t.size()) return v.back();
  const double t0 = t[cursor], t1 = t[cursor + 1];
  if (at <= t0) return v[cursor];
  const double w = t1 > t0 ? (at - t0) / (t1 - t0) : 0.0;
  return v[cursor] + w * (v[cursor + 1] - v[cursor]);
}

}  // namespace

double StudentT975(int dof) {
  // Table for small dof, then the Cornish-Fisher expansion (error < 1e-4 from dof 30 on).
  static constexpr double kTable[] = {0,      12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                      2.201,  2.179,  2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080,
                                      2.074,  2.069,  2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  if (dof <= 0) return std::nan("");
  if (dof <= 30) return kTable[dof];
  const double z = 1.959963984540054, n = dof;
  return z + (z * z * z + z) / (4 * n) + (5 * std::pow(z, 5) + 16 * z * z * z + 3 * z) / (96 * n * n);
}

json CompareRuns(const std::vector<RunRecord>& runs, const std::vector<std::string>& metric_filter) {
  json summaries = json::array();
  json ids = json::array();
  std::vector<json> flat_scenarios, flat_metrics;
  std::set<std::string> scenario_pointers, metric_pointers;
  std::optional<std::set<std::string>> common;
  for (const RunRecord& run : runs) {
    ids.push_back(run.id);
    json summary = {{"id", run.id},
                    {"name", run.name},
                    {"preset", run.preset ? json(*run.preset) : json(nullptr)},
                    {"controller", run.controller},
                    {"status", run.status},
                    {"seed", run.scenario.is_object() && run.scenario.contains("seed") ? run.scenario["seed"] : json(nullptr)},
                    {"end_time", run.end_time ? json(*run.end_time) : json(nullptr)},
                    {"sample_count", run.sample_count},
                    {"wall_seconds", run.wall_seconds ? json(*run.wall_seconds) : json(nullptr)},
                    {"code_version", run.code_version},
                    {"channels", run.channels}};
    summaries.push_back(std::move(summary));
    flat_scenarios.push_back(run.scenario.is_object() ? run.scenario.flatten() : json::object());
    for (const auto& [pointer, value] : flat_scenarios.back().items()) scenario_pointers.insert(pointer);
    flat_metrics.push_back(run.metrics.is_object() ? run.metrics.flatten() : json::object());
    for (const auto& [pointer, value] : flat_metrics.back().items())
      if (StoredNumber(value) || value.is_null()) metric_pointers.insert(pointer);
    std::set<std::string> channels(run.channels.begin(), run.channels.end());
    if (!common) common = channels;
    else {
      std::set<std::string> both;
      std::set_intersection(common->begin(), common->end(), channels.begin(), channels.end(),
                            std::inserter(both, both.begin()));
      common = std::move(both);
    }
  }

  json differences = json::array(), parameters = json::array();
  for (const std::string& pointer : scenario_pointers) {
    json values = json::array();
    bool differ = false, numeric = true;
    for (const json& scenario : flat_scenarios) {
      values.push_back(scenario.contains(pointer) ? scenario[pointer] : json(nullptr));
      differ = differ || values.back() != values.front();
      numeric = numeric && values.back().is_number();
    }
    if (differ) differences.push_back({{"pointer", pointer}, {"values", values}});
    if (IsParameterPointer(pointer) && (values.front().is_primitive()))
      parameters.push_back({{"pointer", pointer}, {"values", std::move(values)}, {"numeric", numeric}, {"differs", differ}});
  }

  json metrics = json::array();
  std::vector<std::string> wanted;
  if (metric_filter.empty()) wanted.assign(metric_pointers.begin(), metric_pointers.end());
  else wanted = metric_filter;
  for (const std::string& pointer : wanted) {
    json values = json::array();
    std::optional<std::size_t> best;
    bool differ = false;
    for (std::size_t i = 0; i < flat_metrics.size(); ++i) {
      const json value = flat_metrics[i].contains(pointer) ? flat_metrics[i][pointer] : json(nullptr);
      values.push_back(MetricCell(value));
      differ = differ || values.back() != values.front();
      if (IsNumber(value) && (!best || value.get<double>() < values[*best].get<double>())) best = i;
    }
    metrics.push_back({{"pointer", pointer},
                       {"values", std::move(values)},
                       {"best", best ? json(*best) : json(nullptr)},
                       {"better", "lower"},
                       {"differs", differ}});
  }
  json common_channels = json::array();
  if (common)
    for (const std::string& name : *common) common_channels.push_back(name);
  return {{"ids", std::move(ids)},         {"runs", std::move(summaries)},   {"differences", std::move(differences)},
          {"parameters", std::move(parameters)}, {"metrics", std::move(metrics)}, {"common_channels", std::move(common_channels)}};
}

std::string ComparisonCsv(const json& comparison) {
  std::vector<const json*> columns;  // differing parameters, then metrics
  std::string text = "id,name,status";
  for (const json& parameter : comparison["parameters"])
    if (parameter["differs"].get<bool>()) {
      columns.push_back(&parameter);
      text.append(",").append(CsvCell(parameter["pointer"]));
    }
  for (const json& metric : comparison["metrics"]) {
    columns.push_back(&metric);
    text.append(",metrics").append(CsvCell(metric["pointer"]));
  }
  text += '\n';
  const json& runs = comparison["runs"];
  for (std::size_t i = 0; i < runs.size(); ++i) {
    text.append(CsvCell(runs[i]["id"])).append(",").append(CsvCell(runs[i]["name"])).append(",").append(CsvCell(runs[i]["status"]));
    for (const json* column : columns) text.append(",").append(CsvCell((*column)["values"][i]));
    text += '\n';
  }
  return text;
}

std::string ComparisonLatex(const json& comparison) {
  std::vector<const json*> parameters, metrics;
  for (const json& parameter : comparison["parameters"])
    if (parameter["differs"].get<bool>()) parameters.push_back(&parameter);
  for (const json& metric : comparison["metrics"]) metrics.push_back(&metric);
  std::string text = "% wmrlab comparison of runs";
  for (const json& id : comparison["ids"]) text.append(" ").append(id.dump());
  text += "; best (lowest) value per metric in bold\n\\begin{tabular}{r";
  for (std::size_t i = 0; i < parameters.size() + metrics.size(); ++i) text += "r";
  text += "}\n\\hline\nrun";
  for (const json* column : parameters) text.append(" & ").append(LatexEscape(ShortName((*column)["pointer"].get<std::string>())));
  for (const json* column : metrics) text.append(" & ").append(LatexEscape(ShortName((*column)["pointer"].get<std::string>())));
  text += " \\\\\n\\hline\n";
  const json& runs = comparison["runs"];
  for (std::size_t i = 0; i < runs.size(); ++i) {
    text += runs[i]["id"].dump();
    for (const json* parameter : parameters) {
      const json& value = (*parameter)["values"][i];
      text.append(" & ").append(value.is_number() ? Significant(value.get<double>())
                                                  : LatexEscape(value.is_string() ? value.get<std::string>() : value.dump()));
    }
    for (const json* metric : metrics) {
      const json& value = (*metric)["values"][i];
      if (!value.is_number()) {
        text += value.is_string() ? " & " + LatexEscape(value.get<std::string>()) : std::string(" & --");  // NaN, Infinity
        continue;
      }
      const bool best = (*metric)["best"].is_number() && (*metric)["best"].get<std::size_t>() == i;
      text.append(best ? " & \\textbf{" : " & ").append(Significant(value.get<double>())).append(best ? "}" : "");
    }
    text += " \\\\\n";
  }
  text += "\\hline\n\\end{tabular}\n";
  return text;
}

json ChannelBands(const std::vector<Series>& series, const std::string& channel, int points) {
  double end = 0;
  std::vector<std::pair<const std::vector<double>*, const std::vector<double>*>> columns;
  for (const Series& s : series) {
    const auto it = std::find(s.channels.begin(), s.channels.end(), channel);
    if (it == s.channels.end() || s.columns.empty() || s.columns.front().empty()) continue;
    const auto& t = s.columns.front();
    columns.push_back({&t, &s.columns[static_cast<std::size_t>(it - s.channels.begin())]});
    end = std::max(end, t.back());
  }
  json t = json::array(), mean = json::array(), lower = json::array(), upper = json::array(), lo = json::array(),
       hi = json::array(), count = json::array();
  std::vector<std::size_t> cursors(columns.size(), 0);
  for (int p = 0; p < points; ++p) {
    const double at = points == 1 ? 0.0 : end * p / (points - 1);
    double sum = 0, sum_sq = 0, minimum = std::numeric_limits<double>::infinity(), maximum = -minimum;
    int n = 0;
    for (std::size_t r = 0; r < columns.size(); ++r) {
      const double value = Interpolate(*columns[r].first, *columns[r].second, at, cursors[r]);
      if (!std::isfinite(value)) continue;
      ++n;
      sum += value;
      sum_sq += value * value;
      minimum = std::min(minimum, value);
      maximum = std::max(maximum, value);
    }
    t.push_back(at);
    count.push_back(n);
    if (n == 0) {
      for (json* column : {&mean, &lower, &upper, &lo, &hi}) column->push_back(nullptr);
      continue;
    }
    const double m = sum / n;
    const double variance = n > 1 ? std::max(0.0, (sum_sq - n * m * m) / (n - 1)) : 0.0;
    const double half = n > 1 ? StudentT975(n - 1) * std::sqrt(variance / n) : 0.0;
    mean.push_back(m);
    lower.push_back(m - half);
    upper.push_back(m + half);
    lo.push_back(minimum);
    hi.push_back(maximum);
  }
  return {{"channel", channel}, {"n", columns.size()}, {"t", std::move(t)},     {"count", std::move(count)},
          {"mean", std::move(mean)}, {"lower", std::move(lower)}, {"upper", std::move(upper)}, {"min", std::move(lo)},
          {"max", std::move(hi)},  {"confidence", 0.95}};
}

}  // namespace wmrlab
