#include "server/research/study_spec.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <regex>
#include <set>
#include <system_error>

#include "server/common/json_fields.h"
#include "server/scenarios/json_file.h"
#include "server/scenarios/scenario_overrides.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using json = nlohmann::json;

bool IsLabel(const std::string& text) {
  static const std::regex pattern("[A-Za-z0-9_.-]{1,64}");
  return std::regex_match(text, pattern);
}

// A short string field: required ones report a missing key; every present one must be a string.
std::string Text(const json& object, const char* key, const std::string& at, bool required, ValidationIssues& issues,
                 std::size_t max_length = 4000) {
  if (!object.contains(key)) {
    if (required) issues.Add(at + "/" + key, "is required (a string)");
    return "";
  }
  const json& value = object[key];
  if (!value.is_string() || value.get<std::string>().size() > max_length) {
    issues.Add(at + "/" + key, "must be a string of at most " + std::to_string(max_length) + " characters", &value);
    return "";
  }
  return value.get<std::string>();
}

// Where the key comes from: "/reduced/<key>" when the reduced study replaces it.
struct Source {
  const json* value = nullptr;
  std::string at;
};

Source Pick(const json& document, const char* key, bool reduced) {
  if (reduced && document.contains("reduced") && document["reduced"].is_object() && document["reduced"].contains(key))
    return {&document["reduced"][key], std::string("/reduced/") + key};
  if (document.contains(key)) return {&document[key], std::string("/") + key};
  return {nullptr, std::string("/") + key};
}

void ParseGroups(const Source& source, Study& study, ValidationIssues& issues) {
  if (!source.value) {
    issues.Add(source.at, "is required: an array of batch documents, each with a \"label\"");
    return;
  }
  if (!source.value->is_array() || source.value->empty() || source.value->size() > kMaxStudyGroups) {
    issues.Add(source.at, "must be an array of 1 to " + std::to_string(kMaxStudyGroups) + " batch documents", source.value);
    return;
  }
  std::set<std::string> labels;
  std::size_t total = 0;
  for (std::size_t i = 0; i < source.value->size(); ++i) {
    const json& item = (*source.value)[i];
    const std::string at = source.at + "/" + std::to_string(i);
    if (!item.is_object()) {
      issues.Add(at, "must be a batch document with a \"label\"", &item);
      continue;
    }
    StudyGroup group;
    group.label = Text(item, "label", at, true, issues, 64);
    if (item.contains("label") && item["label"].is_string() && !IsLabel(group.label))
      issues.Add(at + "/label", "must match [A-Za-z0-9_.-]{1,64}", &item["label"]);
    else if (!group.label.empty() && !labels.insert(group.label).second)
      issues.Add(at + "/label", "must be unique in the study", &item["label"]);
    group.batch = item;
    group.batch.erase("label");
    // A group of one run (the base alone) is a list of one empty point: a batch needs
    // parameters, points or seeds, but a study often compares single deterministic runs.
    if (!group.batch.contains("parameters") && !group.batch.contains("points") && !group.batch.contains("seeds") &&
        !group.batch.contains("mode")) {
      group.batch["mode"] = "list";
      group.batch["points"] = json::array({json::object()});
    }
    if (item.contains("executor"))
      issues.Add(at + "/executor", "is chosen for the whole study (wmrlab study --executor), not per group", &item["executor"]);
    ValidationIssues batch_issues;
    const BatchSpec spec = ParseBatchSpec(group.batch, batch_issues);
    for (const auto& issue : batch_issues.issues()) issues.AddRendered(at + issue.pointer, issue.rule, issue.got);
    if (batch_issues.empty()) {
      group.plan = ExpandBatch(spec);
      group.members = group.plan.size();
      total += group.members;
    }
    study.groups.push_back(std::move(group));
  }
  if (total > kMaxStudyMembers)
    issues.AddRendered(source.at, "must make at most " + std::to_string(kMaxStudyMembers) + " runs in all",
                       std::to_string(total) + " runs");
}

void ParseMetrics(const Source& source, Study& study, ValidationIssues& issues) {
  if (!source.value) {
    issues.Add(source.at, "is required: [{\"name\", \"pointer\", \"unit\"}]");
    return;
  }
  if (!source.value->is_array() || source.value->empty() || source.value->size() > kMaxStudyMetrics) {
    issues.Add(source.at, "must be an array of 1 to " + std::to_string(kMaxStudyMetrics) + " metrics", source.value);
    return;
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < source.value->size(); ++i) {
    const json& item = (*source.value)[i];
    const std::string at = source.at + "/" + std::to_string(i);
    if (!item.is_object()) {
      issues.Add(at, "must be an object {\"name\", \"pointer\", \"unit\"}", &item);
      continue;
    }
    RequireKnownFields(item, at, {"name", "pointer", "unit", "description"}, issues);
    StudyMetric metric;
    metric.name = Text(item, "name", at, true, issues, 64);
    if (item.contains("name") && item["name"].is_string() && !IsLabel(metric.name))
      issues.Add(at + "/name", "must match [A-Za-z0-9_.-]{1,64}", &item["name"]);
    else if (!metric.name.empty() && !names.insert(metric.name).second)
      issues.Add(at + "/name", "must be unique in the study", &item["name"]);
    metric.pointer = Text(item, "pointer", at, true, issues, kMaxOverridePointerLength);
    std::string rule;
    if (!metric.pointer.empty() && !SplitPointer(metric.pointer, rule))
      issues.Add(at + "/pointer", "must be a JSON pointer into the run's metrics (/errors/y_e/rms): " + rule, &item["pointer"]);
    metric.unit = Text(item, "unit", at, false, issues, 32);
    study.metrics.push_back(std::move(metric));
  }
}

const std::set<std::string>& Aggregates() {
  static const std::set<std::string> known = {"max", "mean", "median", "min", "all"};
  return known;
}

void CheckGroup(const Study& study, const json& rule, const char* key, const std::string& at, ValidationIssues& issues) {
  if (!rule.contains(key) || !rule[key].is_string()) {
    issues.Add(at + "/" + key, "is required: the label of one of the study's runs groups", rule.contains(key) ? &rule[key] : nullptr);
    return;
  }
  if (!study.Group(rule[key].get<std::string>())) {
    std::string known;
    for (const auto& group : study.groups) known += (known.empty() ? "" : ", ") + group.label;
    issues.Add(at + "/" + key, "must name a runs group (known: " + known + ")", &rule[key]);
  }
}

void CheckMetric(const Study& study, const json& rule, const std::string& at, ValidationIssues& issues) {
  if (!rule.contains("metric") || !rule["metric"].is_string()) {
    issues.Add(at + "/metric", "is required: the name of one of the study's metrics", rule.contains("metric") ? &rule["metric"] : nullptr);
    return;
  }
  if (!study.Metric(rule["metric"].get<std::string>())) {
    std::string known;
    for (const auto& metric : study.metrics) known += (known.empty() ? "" : ", ") + metric.name;
    issues.Add(at + "/metric", "must name a metric of the study (known: " + known + ")", &rule["metric"]);
  }
}

void CheckChoice(const json& rule, const char* key, const std::string& at, const std::set<std::string>& allowed,
                 bool required, ValidationIssues& issues) {
  std::string list;
  for (const auto& value : allowed) list += (list.empty() ? "" : ", ") + value;
  if (!rule.contains(key)) {
    if (required) issues.Add(at + "/" + key, "is required: one of " + list);
    return;
  }
  if (!rule[key].is_string() || !allowed.count(rule[key].get<std::string>()))
    issues.Add(at + "/" + key, "must be one of " + list, &rule[key]);
}

void CheckRule(const Study& study, const json& rule, const std::string& at, int depth, bool named, ValidationIssues& issues) {
  if (!rule.is_object()) {
    issues.Add(at, "must be a verdict rule object {\"rule\": threshold | ranking | paired_difference | all | unverifiable, ...}", &rule);
    return;
  }
  if (depth > kMaxRuleDepth) {
    issues.Add(at, "nests \"all\" rules deeper than " + std::to_string(kMaxRuleDepth));
    return;
  }
  const std::string kind = rule.contains("rule") && rule["rule"].is_string() ? rule["rule"].get<std::string>() : "";
  std::initializer_list<const char*> common = {"rule", "where", "note"};
  std::vector<const char*> known(common);
  if (named) {
    known.push_back("name");
    known.push_back("expected");
    known.push_back("expected_reduced");
  }
  if (kind == "threshold") {
    for (const char* key : {"group", "metric", "op", "value", "aggregate"}) known.push_back(key);
    CheckGroup(study, rule, "group", at, issues);
    CheckMetric(study, rule, at, issues);
    CheckChoice(rule, "op", at, {"<", "<=", ">", ">="}, true, issues);
    CheckChoice(rule, "aggregate", at, Aggregates(), false, issues);
    if (!rule.contains("value") || !rule["value"].is_number() || !std::isfinite(rule["value"].get<double>()))
      issues.Add(at + "/value", "is required: a finite number", rule.contains("value") ? &rule["value"] : nullptr);
  } else if (kind == "ranking") {
    for (const char* key : {"metric", "order", "aggregate", "direction"}) known.push_back(key);
    CheckMetric(study, rule, at, issues);
    CheckChoice(rule, "aggregate", at, {"max", "mean", "median", "min"}, false, issues);
    CheckChoice(rule, "direction", at, {"ascending", "descending"}, false, issues);
    if (!rule.contains("order") || !rule["order"].is_array() || rule["order"].size() < 2 ||
        rule["order"].size() > kMaxStudyGroups) {
      issues.Add(at + "/order", "is required: an array of 2 or more group labels", rule.contains("order") ? &rule["order"] : nullptr);
    } else {
      std::set<std::string> seen;
      for (std::size_t i = 0; i < rule["order"].size(); ++i) {
        const json& item = rule["order"][i];
        const std::string item_at = at + "/order/" + std::to_string(i);
        if (!item.is_string() || !study.Group(item.get<std::string>()))
          issues.Add(item_at, "must name a runs group", &item);
        else if (!seen.insert(item.get<std::string>()).second)
          issues.Add(item_at, "must not repeat a group", &item);
      }
    }
  } else if (kind == "paired_difference") {
    for (const char* key : {"a", "b", "metric", "expect", "confidence", "test"}) known.push_back(key);
    CheckGroup(study, rule, "a", at, issues);
    CheckGroup(study, rule, "b", at, issues);
    CheckMetric(study, rule, at, issues);
    CheckChoice(rule, "expect", at, {"a<b", "a>b"}, true, issues);
    CheckChoice(rule, "test", at, {"t", "wilcoxon"}, false, issues);
    if (rule.contains("confidence") &&
        (!rule["confidence"].is_number() || !(rule["confidence"].get<double>() >= 0.5) || !(rule["confidence"].get<double>() < 1)))
      issues.Add(at + "/confidence", "must be a number in [0.5, 1)", &rule["confidence"]);
    const StudyGroup* a = rule.contains("a") && rule["a"].is_string() ? study.Group(rule["a"].get<std::string>()) : nullptr;
    const StudyGroup* b = rule.contains("b") && rule["b"].is_string() ? study.Group(rule["b"].get<std::string>()) : nullptr;
    if (a && b && a == b) issues.Add(at + "/b", "must name another group than a", &rule["b"]);
    if (a && b && a->members && b->members && a->members != b->members)
      issues.AddRendered(at + "/b", "must have as many members as group a (members are paired by index: same seeds, same grid)",
                         std::to_string(b->members) + " members against " + std::to_string(a->members));
  } else if (kind == "all") {
    known.push_back("rules");
    if (!rule.contains("rules") || !rule["rules"].is_array() || rule["rules"].empty() || rule["rules"].size() > kMaxStudyVerdicts) {
      issues.Add(at + "/rules", "is required: an array of 1 to " + std::to_string(kMaxStudyVerdicts) + " rules",
                 rule.contains("rules") ? &rule["rules"] : nullptr);
    } else {
      for (std::size_t i = 0; i < rule["rules"].size(); ++i)
        CheckRule(study, rule["rules"][i], at + "/rules/" + std::to_string(i), depth + 1, false, issues);
    }
  } else if (kind == "unverifiable") {
    known.push_back("reason");
    if (!rule.contains("reason") || !rule["reason"].is_string() || rule["reason"].get<std::string>().empty())
      issues.Add(at + "/reason", "is required: why the claim cannot be checked", rule.contains("reason") ? &rule["reason"] : nullptr);
  } else {
    issues.Add(at + "/rule", "must be one of threshold, ranking, paired_difference, all, unverifiable",
               rule.contains("rule") ? &rule["rule"] : nullptr);
    return;
  }
  // Not a structured binding: clang 14 (the fuzz build) cannot capture one in a lambda.
  for (const auto& item : rule.items()) {
    const std::string& key = item.key();
    if (std::find_if(known.begin(), known.end(), [&](const char* k) { return key == k; }) == known.end())
      issues.Add(at + "/" + PointerToken(key), "is not a field of a " + kind + " rule", &item.value());
  }
  if (rule.contains("where")) {
    const json& where = rule["where"];
    if (!where.is_object() || where.empty() || where.size() > kMaxBatchParameters) {
      issues.Add(at + "/where", "must be an object of 1 to " + std::to_string(kMaxBatchParameters) +
                 " scenario pointers -> the member's value (a grid point)", &where);
    } else {
      for (const auto& [pointer, value] : where.items()) {
        std::string why;
        if (!SplitPointer(pointer, why))
          issues.Add(at + "/where/" + PointerToken(pointer), "must be a scenario JSON pointer: " + why);
        (void)value;
      }
    }
  }
}

std::string Expected(const json& object, const char* key, const std::string& at, bool required, ValidationIssues& issues) {
  if (!object.contains(key)) {
    if (required) issues.Add(at + "/" + key, "is required: reproduced, not_reproduced or unverifiable (CI fails when the verdict differs)");
    return "";
  }
  const json& value = object[key];
  if (!value.is_string() || !IsVerdictValue(value.get<std::string>())) {
    issues.Add(at + "/" + key, "must be reproduced, not_reproduced or unverifiable", &value);
    return "";
  }
  return value.get<std::string>();
}

void ParseVerdicts(const json& document, Study& study, bool reduced, ValidationIssues& issues) {
  const Source single = Pick(document, "verdict", reduced);
  const Source list = Pick(document, "verdicts", reduced);
  if (single.value && list.value) {
    issues.Add("/verdicts", "must not be given together with verdict (one or the other)");
    return;
  }
  if (!single.value && !list.value) {
    issues.Add("/verdict", "is required: a verdict rule (or \"verdicts\": a list of named rules)");
    return;
  }
  if (single.value) {
    CheckRule(study, *single.value, single.at, 0, false, issues);
    StudyVerdict verdict{"verdict", *single.value, Expected(document, "expected_verdict", "", true, issues)};
    const std::string reduced_expected = Expected(document, "expected_verdict_reduced", "", false, issues);
    if (reduced && !reduced_expected.empty()) verdict.expected = reduced_expected;
    study.verdicts.push_back(std::move(verdict));
    return;
  }
  if (!list.value->is_array() || list.value->empty() || list.value->size() > kMaxStudyVerdicts) {
    issues.Add(list.at, "must be an array of 1 to " + std::to_string(kMaxStudyVerdicts) + " named rules", list.value);
    return;
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < list.value->size(); ++i) {
    const json& item = (*list.value)[i];
    const std::string at = list.at + "/" + std::to_string(i);
    CheckRule(study, item, at, 0, true, issues);
    if (!item.is_object()) continue;
    StudyVerdict verdict;
    verdict.name = Text(item, "name", at, true, issues, 64);
    if (item.contains("name") && item["name"].is_string() && !IsLabel(verdict.name))
      issues.Add(at + "/name", "must match [A-Za-z0-9_.-]{1,64}", &item["name"]);
    else if (!verdict.name.empty() && !names.insert(verdict.name).second)
      issues.Add(at + "/name", "must be unique in the study", &item["name"]);
    verdict.rule = item;
    verdict.expected = Expected(item, "expected", at, true, issues);
    const std::string reduced_expected = Expected(item, "expected_reduced", at, false, issues);
    if (reduced && !reduced_expected.empty()) verdict.expected = reduced_expected;
    study.verdicts.push_back(std::move(verdict));
  }
}

}  // namespace

const StudyGroup* Study::Group(const std::string& label) const {
  for (const auto& group : groups)
    if (group.label == label) return &group;
  return nullptr;
}

const StudyMetric* Study::Metric(const std::string& metric_name) const {
  for (const auto& metric : metrics)
    if (metric.name == metric_name) return &metric;
  return nullptr;
}

bool IsStudyName(const std::string& name) {
  static const std::regex pattern("[a-z0-9-]{1,64}");
  return std::regex_match(name, pattern);
}

bool IsVerdictValue(const std::string& value) {
  return value == "reproduced" || value == "not_reproduced" || value == "unverifiable";
}

Study ParseStudy(const json& document, const std::string& name, bool reduced, ValidationIssues& issues) {
  Study study;
  study.name = name;
  study.reduced = reduced;
  study.document = document;
  if (!document.is_object()) {
    issues.Add("", "must be a study object (docs/studies.md)", &document);
    return study;
  }
  RequireKnownFields(document, "",
                     {"name", "paper", "title", "claim", "where", "preset_claim", "paper_values", "runs", "metrics",
                      "verdict", "verdicts", "reduced", "expected_verdict", "expected_verdict_reduced", "assumptions",
                      "notes", "$comment"},
                     issues);
  if (!IsStudyName(name)) issues.AddRendered("/name", "the file's name must match [a-z0-9-]{1,64}", name);
  if (document.contains("name") && document["name"] != name)
    issues.Add("/name", "must equal the file's name " + name, &document["name"]);
  study.paper = Text(document, "paper", "", true, issues, 64);
  study.title = Text(document, "title", "", true, issues, 300);
  study.claim = Text(document, "claim", "", true, issues);
  study.where = Text(document, "where", "", true, issues, 300);
  study.preset_claim = Text(document, "preset_claim", "", false, issues, 64);
  study.notes = Text(document, "notes", "", false, issues, 20000);
  if (document.contains("paper_values")) {
    const json& values = document["paper_values"];
    if (!values.is_array() || values.size() > 200) {
      issues.Add("/paper_values", "must be an array (at most 200) of {\"label\", \"value\", \"unit\"}", &values);
    } else {
      for (std::size_t i = 0; i < values.size(); ++i) {
        const std::string at = "/paper_values/" + std::to_string(i);
        if (!values[i].is_object()) {
          issues.Add(at, "must be an object {\"label\", \"value\", \"unit\"}", &values[i]);
          continue;
        }
        Text(values[i], "label", at, true, issues, 200);
        if (!values[i].contains("value") || !(values[i]["value"].is_number() || values[i]["value"].is_string()))
          issues.Add(at + "/value", "is required: a number (or a string such as \"< 1e-3\")",
                     values[i].contains("value") ? &values[i]["value"] : nullptr);
      }
      study.paper_values = values;
    }
  }
  if (document.contains("assumptions")) {
    const json& assumptions = document["assumptions"];
    if (!assumptions.is_array() || assumptions.size() > 100 ||
        !std::all_of(assumptions.begin(), assumptions.end(), [](const json& a) { return a.is_string(); }))
      issues.Add("/assumptions", "must be an array of strings", &assumptions);
    else
      study.assumptions = assumptions;
  }
  if (document.contains("reduced")) {
    const json& block = document["reduced"];
    study.has_reduced = true;
    if (!block.is_object()) {
      issues.Add("/reduced", "must be an object whose keys (runs, metrics, verdict, verdicts) replace the study's", &block);
    } else {
      RequireKnownFields(block, "/reduced", {"runs", "metrics", "verdict", "verdicts", "note"}, issues);
      study.reduced_note = Text(block, "note", "/reduced", false, issues, 2000);
    }
  }
  ParseGroups(Pick(document, "runs", reduced), study, issues);
  ParseMetrics(Pick(document, "metrics", reduced), study, issues);
  ParseVerdicts(document, study, reduced, issues);
  // An engine extension (docs/studies.md): a paper value may name the aggregate of ours it is
  // compared with, {"ours": {"group", "metric", "aggregate", "where"}}, shown beside it.
  for (std::size_t i = 0; i < study.paper_values.size(); ++i) {
    const json& value = study.paper_values[i];
    if (!value.is_object() || !value.contains("ours")) continue;
    const std::string at = "/paper_values/" + std::to_string(i) + "/ours";
    const json& ours = value["ours"];
    if (!ours.is_object()) {
      issues.Add(at, "must be an object {\"group\", \"metric\", \"aggregate\"}", &ours);
      continue;
    }
    RequireKnownFields(ours, at, {"group", "metric", "aggregate", "where"}, issues);
    CheckGroup(study, ours, "group", at, issues);
    CheckMetric(study, ours, at, issues);
    CheckChoice(ours, "aggregate", at, {"max", "mean", "median", "min"}, false, issues);
  }
  return study;
}

Study LoadStudy(const std::filesystem::path& studies_directory, const std::string& name_or_path, bool reduced) {
  std::filesystem::path path;
  std::string name = name_or_path;
  if (name_or_path.size() > 5 && name_or_path.ends_with(".json")) {
    path = name_or_path;
    name = path.stem().string();
  } else {
    if (!IsStudyName(name_or_path))
      throw InputError("study name " + name_or_path + " must match [a-z0-9-]{1,64} (or be a path to a .json file)");
    path = studies_directory / (name_or_path + ".json");
    std::error_code code;
    if (!std::filesystem::exists(path, code)) throw InputError("no study " + name_or_path + " in " + studies_directory.string() + " (wmrlab study --list)");
  }
  const json document = ReadJsonFile(path);
  ValidationIssues issues;
  Study study = ParseStudy(document, name, reduced, issues);
  issues.ThrowIfAny();
  return study;
}

std::vector<StudyListing> ListStudies(const std::filesystem::path& studies_directory) {
  std::vector<StudyListing> list;
  std::error_code code;
  for (const auto& entry : std::filesystem::directory_iterator(studies_directory, code)) {
    if (entry.path().extension() != ".json") continue;
    StudyListing listing{entry.path().stem().string(), entry.path(), std::nullopt, ""};
    try {
      listing.study = LoadStudy(studies_directory, entry.path().string(), false);
    } catch (const ValidationError& e) {
      for (const auto& issue : e.issues()) listing.error += (listing.error.empty() ? "" : "; ") + issue.Message();
    } catch (const std::exception& e) {
      listing.error = e.what();
    }
    list.push_back(std::move(listing));
  }
  std::sort(list.begin(), list.end(), [](const auto& x, const auto& y) { return x.name < y.name; });
  return list;
}

std::filesystem::path FindStudiesDirectory() {
  if (const char* from_environment = std::getenv("WMRLAB_STUDIES_DIR"); from_environment && *from_environment)
    return from_environment;
  std::error_code code;
  const auto executable = std::filesystem::read_symlink("/proc/self/exe", code);
  if (!code) {
    const auto beside = executable.parent_path().parent_path() / "studies";
    if (std::filesystem::is_directory(beside, code)) return beside;
  }
  return std::filesystem::path(WMRLAB_SOURCE_DIR) / "studies";
}

}  // namespace wmrlab
