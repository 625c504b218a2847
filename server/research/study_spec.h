#pragma once
// A study file (studies/<name>.json; the contract is docs/studies.md) parsed and checked: the
// paper's claim, the groups of runs (each one batch document, server/research/batch_plan.h),
// the metrics extracted from each run, and the verdict rules. Every problem is reported at once
// with its JSON pointer into the file (/runs/1/seeds/count, /verdict/group), like a batch's.
// With `reduced`, the keys of the file's "reduced" object replace the top-level ones (CI's
// version); their problems are reported under /reduced/<key>.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/research/batch_plan.h"
#include "sim/validation.h"

namespace wmrlab {

inline constexpr std::size_t kMaxStudyGroups = 32;
inline constexpr std::size_t kMaxStudyMetrics = 64;
inline constexpr std::size_t kMaxStudyVerdicts = 64;
inline constexpr std::size_t kMaxStudyMembers = 20000;  // all groups together
inline constexpr int kMaxRuleDepth = 8;                 // nested "all" rules

struct StudyGroup {
  std::string label;
  nlohmann::json batch;  // the batch document without "label"
  std::size_t members = 0;  // after expansion
  std::vector<BatchMember> plan;
};

struct StudyMetric {
  std::string name;
  std::string pointer;  // into the run's metrics document
  std::string unit;
};

struct StudyVerdict {
  std::string name;        // "verdict" for the single `verdict`
  nlohmann::json rule;     // checked: its groups and metrics exist
  std::string expected;    // reproduced | not_reproduced | unverifiable ("" = none stated)
};

struct Study {
  std::string name;
  std::string paper, title, claim, where, preset_claim, notes, reduced_note;
  nlohmann::json paper_values = nlohmann::json::array();
  nlohmann::json assumptions = nlohmann::json::array();
  std::vector<StudyGroup> groups;
  std::vector<StudyMetric> metrics;
  std::vector<StudyVerdict> verdicts;
  bool reduced = false;
  bool has_reduced = false;  // the file has a "reduced" object
  nlohmann::json document;   // the file as read

  const StudyGroup* Group(const std::string& label) const;
  const StudyMetric* Metric(const std::string& name) const;
};

bool IsStudyName(const std::string& name);
bool IsVerdictValue(const std::string& value);

// Parses and checks `document`; `name` is the file stem (the "name" field must equal it when
// given). Problems go to `issues`; the result is usable only when none were added.
Study ParseStudy(const nlohmann::json& document, const std::string& name, bool reduced, ValidationIssues& issues);

// Reads studies/<name>.json (or a path ending in .json); throws InputError for a missing or
// malformed file and ValidationError with every problem of its content.
Study LoadStudy(const std::filesystem::path& studies_directory, const std::string& name_or_path, bool reduced);

// The study files of a directory, by name (files that do not parse are listed with their error).
struct StudyListing {
  std::string name;
  std::filesystem::path path;
  std::optional<Study> study;  // full version
  std::string error;           // why it did not load
};
std::vector<StudyListing> ListStudies(const std::filesystem::path& studies_directory);

// $WMRLAB_STUDIES_DIR, <executable>/../studies, or the source tree's studies/ (as the presets).
std::filesystem::path FindStudiesDirectory();

}  // namespace wmrlab
