#pragma once
// Validation problems for user input (scenarios, live parameter changes, REST bodies).
// Every problem names the field as a JSON Pointer, the value found and the rule broken, and all
// problems are collected before reporting, so a user fixes a scenario in one pass.

#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace wmrlab {

struct ValidationIssue {
  std::string pointer;  // JSON Pointer of the field, e.g. "/controller/params/k1"
  std::string rule;     // what the field must be, e.g. "must be > 0"
  std::string got;      // the offending value, rendered as compact JSON ("" when missing)

  // "/controller/params/k1: must be > 0, got -2"
  std::string Message() const;
};

// Collects issues under a JSON Pointer prefix; cheap to copy into nested scopes.
class ValidationIssues {
 public:
  void Add(std::string pointer, std::string rule, const nlohmann::json* got = nullptr);
  void AddRendered(std::string pointer, std::string rule, std::string got);
  void Append(const ValidationIssues& other);
  bool empty() const { return issues_.empty(); }
  std::size_t size() const { return issues_.size(); }
  const std::vector<ValidationIssue>& issues() const { return issues_; }
  // One issue per line.
  std::string Message() const;
  // Throws ValidationError when any issue was recorded.
  void ThrowIfAny() const;

 private:
  std::vector<ValidationIssue> issues_;
};

// Bad user input: carries every issue found. Thrown only across the parse/validate boundary.
class ValidationError : public std::runtime_error {
 public:
  explicit ValidationError(std::vector<ValidationIssue> issues);
  ValidationError(std::string pointer, std::string rule, const nlohmann::json* got = nullptr);
  const std::vector<ValidationIssue>& issues() const { return issues_; }

 private:
  std::vector<ValidationIssue> issues_;
};

// Renders a JSON value for a message: compact, at most ~80 characters, invalid UTF-8 replaced.
std::string RenderValue(const nlohmann::json& value);

// Escapes one reference token for a JSON Pointer ("~" -> "~0", "/" -> "~1").
std::string PointerToken(const std::string& key);

}  // namespace wmrlab
