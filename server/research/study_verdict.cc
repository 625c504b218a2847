#include "server/research/study_verdict.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "server/research/study_stats.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Number(double value) {
  if (std::isnan(value)) return "NaN";
  char text[64];
  std::snprintf(text, sizeof text, "%.6g", value);
  return text;
}

json JsonNumber(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

bool SameValue(const json& a, const json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return x == y || std::fabs(x - y) <= 1e-12 * std::max(std::fabs(x), std::fabs(y));
  }
  return a == b;
}

// The group's members at the rule's grid point. A pointer the group does not vary at all does
// not restrict it (its members all have the base's value there).
std::vector<const StudyMemberResult*> Members(const StudyGroupResult& group, const json& rule) {
  std::vector<const StudyMemberResult*> selected;
  for (const auto& member : group.members) {
    bool keep = true;
    if (rule.contains("where") && rule["where"].is_object()) {
      // Not a structured binding: clang 14 (the fuzz build) cannot capture one in a lambda.
      for (const auto& item : rule["where"].items()) {
        const std::string& pointer = item.key();
        const json& wanted = item.value();
        const bool varied = std::any_of(group.members.begin(), group.members.end(),
                                        [&](const StudyMemberResult& m) { return m.values.contains(pointer); });
        if (varied && (!member.values.contains(pointer) || !SameValue(member.values[pointer], wanted))) keep = false;
      }
    }
    if (keep) selected.push_back(&member);
  }
  return selected;
}

const StudyGroupResult* FindGroup(const std::vector<StudyGroupResult>& groups, const std::string& label) {
  for (const auto& group : groups)
    if (group.label == label) return &group;
  return nullptr;
}

std::size_t MetricIndex(const Study& study, const std::string& name) {
  for (std::size_t i = 0; i < study.metrics.size(); ++i)
    if (study.metrics[i].name == name) return i;
  return 0;  // ParseStudy checked the name
}

std::vector<double> Values(const std::vector<const StudyMemberResult*>& members, std::size_t metric) {
  std::vector<double> values;
  for (const auto* member : members) values.push_back(metric < member->metrics.size() ? member->metrics[metric] : kNaN);
  return values;
}

std::size_t CountNaN(const std::vector<double>& values) {
  return static_cast<std::size_t>(std::count_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }));
}

double Aggregate(const std::vector<double>& values, const std::string& how) {
  if (values.empty() || CountNaN(values) > 0) return kNaN;
  const SampleSummary summary = Summarize(values);
  if (how == "max") return summary.max;
  if (how == "min") return summary.min;
  if (how == "median") return summary.median;
  return summary.mean;
}

bool Compare(double value, const std::string& op, double bound) {
  if (op == "<") return value < bound;
  if (op == "<=") return value <= bound;
  if (op == ">") return value > bound;
  return value >= bound;
}

std::string Failed(std::size_t nan, std::size_t n) {
  return nan ? " (" + std::to_string(nan) + " of " + std::to_string(n) + " runs have no value: not finished or metric missing)" : "";
}

json Threshold(const Study& study, const json& rule, const std::vector<StudyGroupResult>& groups) {
  const std::string label = rule["group"], metric = rule["metric"], op = rule["op"];
  const std::string how = rule.value("aggregate", std::string("mean"));
  const double bound = rule["value"].get<double>();
  const StudyMetric& spec = *study.Metric(metric);
  const StudyGroupResult* group = FindGroup(groups, label);
  const std::vector<double> values = group ? Values(Members(*group, rule), MetricIndex(study, metric)) : std::vector<double>{};
  json out = {{"n", values.size()}, {"failed", CountNaN(values)}};
  const std::string unit = spec.unit.empty() ? "" : " " + spec.unit;
  if (values.empty()) {
    out["verdict"] = "not_reproduced";
    out["reason"] = "group " + label + " has no member at this grid point";
    return out;
  }
  bool holds;
  std::string text;
  if (how == "all") {
    std::size_t satisfied = 0;
    for (double v : values) satisfied += Compare(v, op, bound) ? 1 : 0;
    holds = satisfied == values.size();
    out["satisfied"] = satisfied;
    text = std::to_string(satisfied) + " of " + std::to_string(values.size()) + " runs of " + label + " have " + metric +
           " " + op + " " + Number(bound) + unit;
  } else {
    const double value = Aggregate(values, how);
    holds = Compare(value, op, bound);
    out["aggregate_value"] = JsonNumber(value);
    text = how + " " + metric + " of " + label + " = " + Number(value) + unit + (holds ? " satisfies " : " fails ") + op +
           " " + Number(bound) + unit;
  }
  out["verdict"] = holds ? "reproduced" : "not_reproduced";
  out["reason"] = text + Failed(CountNaN(values), values.size());
  return out;
}

json Ranking(const Study& study, const json& rule, const std::vector<StudyGroupResult>& groups) {
  const std::string metric = rule["metric"];
  const std::string how = rule.value("aggregate", std::string("mean"));
  const bool ascending = rule.value("direction", std::string("ascending")) == "ascending";
  const StudyMetric& spec = *study.Metric(metric);
  json aggregates = json::object();
  std::vector<std::pair<std::string, double>> order;
  std::size_t failed = 0;
  for (const auto& label_json : rule["order"]) {
    const std::string label = label_json;
    const StudyGroupResult* group = FindGroup(groups, label);
    const std::vector<double> values = group ? Values(Members(*group, rule), MetricIndex(study, metric)) : std::vector<double>{};
    failed += CountNaN(values);
    const double value = Aggregate(values, how);
    aggregates[label] = JsonNumber(value);
    order.emplace_back(label, value);
  }
  bool holds = true;
  for (std::size_t i = 1; i < order.size(); ++i) {
    const double previous = order[i - 1].second, current = order[i].second;
    if (!(ascending ? previous < current : previous > current)) holds = false;
  }
  std::vector<std::pair<std::string, double>> observed = order;
  std::stable_sort(observed.begin(), observed.end(), [&](const auto& x, const auto& y) {
    if (std::isnan(x.second) != std::isnan(y.second)) return std::isnan(y.second);  // NaN last
    return ascending ? x.second < y.second : x.second > y.second;
  });
  json observed_order = json::array();
  std::string text = how + " " + metric + ": ";
  for (std::size_t i = 0; i < observed.size(); ++i) {
    observed_order.push_back(observed[i].first);
    text += (i ? (ascending ? " < " : " > ") : "") + observed[i].first + " " + Number(observed[i].second) +
            (spec.unit.empty() ? "" : " " + spec.unit);
  }
  std::string expected_text;
  for (const auto& label : rule["order"]) expected_text += (expected_text.empty() ? "" : ascending ? " < " : " > ") + label.get<std::string>();
  text += holds ? " (the claimed order)" : " (claimed: " + expected_text + ")";
  if (failed) text += " (" + std::to_string(failed) + " runs have no value)";
  return {{"verdict", holds ? "reproduced" : "not_reproduced"}, {"reason", text}, {"aggregates", aggregates},
          {"observed_order", observed_order}, {"failed", failed}};
}

json Paired(const Study& study, const json& rule, const std::vector<StudyGroupResult>& groups) {
  const std::string a_label = rule["a"], b_label = rule["b"], metric = rule["metric"], expect = rule["expect"];
  const double confidence = rule.value("confidence", 0.95);
  const std::string test_name = rule.value("test", std::string("t"));
  const StudyMetric& spec = *study.Metric(metric);
  const StudyGroupResult* a_group = FindGroup(groups, a_label);
  const StudyGroupResult* b_group = FindGroup(groups, b_label);
  const std::size_t index = MetricIndex(study, metric);
  const std::vector<double> a = a_group ? Values(Members(*a_group, rule), index) : std::vector<double>{};
  const std::vector<double> b = b_group ? Values(Members(*b_group, rule), index) : std::vector<double>{};
  json out = {{"test", test_name}, {"confidence", confidence}, {"expect", expect}};
  if (a.size() != b.size() || a.size() < 2) {
    out["verdict"] = "not_reproduced";
    out["reason"] = "groups " + a_label + " and " + b_label + " have " + std::to_string(a.size()) + " and " +
                    std::to_string(b.size()) + " members here: a paired test needs equal counts of at least 2";
    return out;
  }
  const PairedExpectation direction = expect == "a<b" ? PairedExpectation::kALess : PairedExpectation::kAGreater;
  const PairedTest test = test_name == "wilcoxon" ? WilcoxonSignedRank(a, b, direction, confidence)
                                                  : PairedTTest(a, b, direction, confidence);
  const std::size_t failed = std::max(CountNaN(a), CountNaN(b));
  out["n"] = test.n;
  out["pairs_left_out"] = a.size() - test.n;
  out["mean_difference"] = JsonNumber(test.mean_difference);
  out["sd_difference"] = JsonNumber(test.sd_difference);
  out["ci"] = {JsonNumber(test.ci_low), JsonNumber(test.ci_high)};
  out["statistic"] = JsonNumber(test.statistic);
  if (test_name == "t") out["df"] = test.df;
  else out["w_plus"] = test.w_plus;
  out["p_value"] = JsonNumber(test.p_value);
  const bool holds = test.significant && failed == 0;
  out["verdict"] = holds ? "reproduced" : "not_reproduced";
  const std::string unit = spec.unit.empty() ? "" : " " + spec.unit;
  char ci[160];
  std::snprintf(ci, sizeof ci, "%g %% CI [%s, %s]%s", 100 * confidence, Number(test.ci_low).c_str(),
                Number(test.ci_high).c_str(), unit.c_str());
  out["reason"] = "mean " + metric + " difference " + a_label + " - " + b_label + " = " + Number(test.mean_difference) +
                  unit + " over " + std::to_string(test.n) + " pairs, " + ci + "; " +
                  (test_name == "t" ? "paired t = " : "Wilcoxon z = ") + Number(test.statistic) + ", one-sided p = " +
                  Number(test.p_value) + (holds ? " < " : " >= ") + Number(1 - confidence) + " for " + expect +
                  (failed ? "; " + std::to_string(failed) + " runs have no value, so the claim is not shown" : "");
  return out;
}

}  // namespace

json JudgeRule(const Study& study, const json& rule, const std::vector<StudyGroupResult>& groups) {
  const std::string kind = rule["rule"];
  json out;
  if (kind == "threshold") {
    out = Threshold(study, rule, groups);
  } else if (kind == "ranking") {
    out = Ranking(study, rule, groups);
  } else if (kind == "paired_difference") {
    out = Paired(study, rule, groups);
  } else if (kind == "all") {
    json parts = json::array();
    std::vector<std::string> verdicts;
    std::string reason;
    for (const auto& sub : rule["rules"]) {
      json part = JudgeRule(study, sub, groups);
      verdicts.push_back(part["verdict"]);
      reason += (reason.empty() ? "" : "; ") + part["reason"].get<std::string>();
      parts.push_back(std::move(part));
    }
    out = {{"verdict", CombineVerdicts(verdicts)}, {"reason", reason}, {"rules", parts}};
  } else {
    out = {{"verdict", "unverifiable"}, {"reason", rule.value("reason", std::string())}};
  }
  out["rule"] = kind;
  if (rule.contains("where")) out["where"] = rule["where"];
  return out;
}

std::string CombineVerdicts(const std::vector<std::string>& verdicts) {
  if (std::any_of(verdicts.begin(), verdicts.end(), [](const std::string& v) { return v == "not_reproduced"; }))
    return "not_reproduced";
  if (std::all_of(verdicts.begin(), verdicts.end(), [](const std::string& v) { return v == "reproduced"; }))
    return "reproduced";
  return "unverifiable";
}

std::vector<std::string> RuleMetrics(const json& rule) {
  std::vector<std::string> names;
  auto add = [&](const std::string& name) {
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  };
  if (rule.contains("metric") && rule["metric"].is_string()) add(rule["metric"]);
  if (rule.contains("rules") && rule["rules"].is_array())
    for (const auto& sub : rule["rules"])
      for (const auto& name : RuleMetrics(sub)) add(name);
  return names;
}

}  // namespace wmrlab
