#include "sim/validation.h"

#include <utility>

namespace wmrlab {

std::string ValidationIssue::Message() const {
  std::string text = (pointer.empty() ? std::string("/") : pointer) + ": " + rule;
  if (!got.empty()) text += ", got " + got;
  return text;
}

void ValidationIssues::Add(std::string pointer, std::string rule, const nlohmann::json* got) {
  issues_.push_back({std::move(pointer), std::move(rule), got ? RenderValue(*got) : std::string()});
}

void ValidationIssues::AddRendered(std::string pointer, std::string rule, std::string got) {
  issues_.push_back({std::move(pointer), std::move(rule), std::move(got)});
}

void ValidationIssues::Append(const ValidationIssues& other) {
  issues_.insert(issues_.end(), other.issues_.begin(), other.issues_.end());
}

std::string ValidationIssues::Message() const {
  std::string text;
  for (const auto& issue : issues_) {
    if (!text.empty()) text += '\n';
    text += issue.Message();
  }
  return text;
}

void ValidationIssues::ThrowIfAny() const {
  if (!issues_.empty()) throw ValidationError(issues_);
}

namespace {
std::string JoinMessages(const std::vector<ValidationIssue>& issues) {
  std::string text;
  for (const auto& issue : issues) {
    if (!text.empty()) text += '\n';
    text += issue.Message();
  }
  return text;
}
}  // namespace

ValidationError::ValidationError(std::vector<ValidationIssue> issues)
    : std::runtime_error(JoinMessages(issues)), issues_(std::move(issues)) {}

ValidationError::ValidationError(std::string pointer, std::string rule, const nlohmann::json* got)
    : ValidationError(std::vector<ValidationIssue>{
          {std::move(pointer), std::move(rule), got ? RenderValue(*got) : std::string()}}) {}

std::string RenderValue(const nlohmann::json& value) {
  // Replace invalid UTF-8 rather than throw: the value is user input and goes into a message.
  std::string text = value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  constexpr std::size_t kMax = 80;
  if (text.size() > kMax) {
    std::size_t cut = kMax;
    // Do not cut inside a UTF-8 sequence.
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
    text = text.substr(0, cut) + "...";
  }
  return text;
}

std::string PointerToken(const std::string& key) {
  std::string token;
  token.reserve(key.size());
  for (char c : key) {
    if (c == '~') token += "~0";
    else if (c == '/') token += "~1";
    else token += c;
  }
  return token;
}

}  // namespace wmrlab
