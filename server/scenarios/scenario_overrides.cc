#include "server/scenarios/scenario_overrides.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// An array index token: "0", or up to 9 digits without a leading zero (RFC 6901 forbids leading
// zeros; 9 digits keep the arithmetic far from overflow and above any real array's size).
std::optional<std::size_t> ArrayIndex(const std::string& token) {
  if (token.empty() || token.size() > 9 || (token.size() > 1 && token[0] == '0')) return std::nullopt;
  std::size_t index = 0;
  for (char c : token) {
    if (c < '0' || c > '9') return std::nullopt;
    index = index * 10 + static_cast<std::size_t>(c - '0');
  }
  return index;
}

std::string Quote(const std::string& token) { return RenderValue(json(token)); }

std::string Where(const std::string& walked) { return walked.empty() ? std::string("the scenario") : walked; }

std::string NotAnIndex(const std::string& where, std::size_t size, const std::string& token) {
  return where + " is an array of " + std::to_string(size) + " elements and " + Quote(token) +
         " is not an index into it (an index is 0, or digits without a leading zero)";
}

std::string PastTheEnd(const std::string& where, std::size_t size, const std::string& token) {
  return where + " is an array of " + std::to_string(size) + " elements: an override replaces an element at 0.." +
         (size == 0 ? std::string("(none)") : std::to_string(size - 1)) + " or appends one at " + std::to_string(size) +
         " or -, not at " + Quote(token);
}

std::string NotAContainer(const std::string& where, const json& node) {
  return where + " is " + (node.is_null() ? std::string("null") : "a " + std::string(node.type_name())) +
         ", not an object or array, so the pointer cannot lead through it";
}

std::string NoSuchKey(const std::string& where, const std::string& token) {
  return where + " has no key " + Quote(token) + " (an override adds a key only at the end of its pointer)";
}

}  // namespace

std::optional<std::vector<std::string>> SplitPointer(std::string_view pointer, std::string& rule) {
  if (pointer.empty() || pointer.front() != '/') {
    rule = "must be a JSON pointer starting with /, such as /controller/params/k1";
    return std::nullopt;
  }
  if (pointer.size() > kMaxOverridePointerLength) {
    rule = "must be a JSON pointer of at most " + std::to_string(kMaxOverridePointerLength) + " characters (this one has " +
           std::to_string(pointer.size()) + ")";
    return std::nullopt;
  }
  std::vector<std::string> tokens(1);
  for (std::size_t i = 1; i < pointer.size(); ++i) {
    const char c = pointer[i];
    if (c == '/') {
      tokens.emplace_back();
    } else if (c == '~') {
      const char next = i + 1 < pointer.size() ? pointer[i + 1] : '\0';
      if (next != '0' && next != '1') {
        rule = "must be a well-formed JSON pointer: '~' must be followed by 0 (for ~) or 1 (for /)";
        return std::nullopt;
      }
      tokens.back() += next == '0' ? '~' : '/';
      ++i;
    } else {
      tokens.back() += c;
    }
  }
  return tokens;
}

std::optional<std::string> ApplyPointerOverride(json& document, std::string_view pointer, json value) {
  std::string rule;
  const auto tokens = SplitPointer(pointer, rule);
  if (!tokens) return rule;
  json* node = &document;
  std::string walked;
  for (std::size_t i = 0; i < tokens->size(); ++i) {
    const std::string& token = (*tokens)[i];
    const bool last = i + 1 == tokens->size();
    const std::string where = Where(walked);
    if (node->is_object()) {
      const auto found = node->find(token);
      if (found == node->end()) {
        if (!last) return NoSuchKey(where, token);
        (*node)[token] = std::move(value);
        return std::nullopt;
      }
      node = &*found;
    } else if (node->is_array()) {
      const std::size_t size = node->size();
      const std::optional<std::size_t> index = token == "-" ? std::optional<std::size_t>(size) : ArrayIndex(token);
      if (!index) return NotAnIndex(where, size, token);
      if (*index > size || (*index == size && !last)) return PastTheEnd(where, size, token);
      if (*index == size) {
        node->push_back(std::move(value));  // exactly one element: the append the pointer names
        return std::nullopt;
      }
      node = &(*node)[*index];
    } else {
      return NotAContainer(where, *node);
    }
    walked += '/';
    walked += PointerToken(token);
  }
  *node = std::move(value);
  return std::nullopt;
}

const json* FindAtPointer(const json& document, std::string_view pointer, std::string& rule) {
  const auto tokens = SplitPointer(pointer, rule);
  if (!tokens) return nullptr;
  const json* node = &document;
  std::string walked;
  for (const std::string& token : *tokens) {
    const std::string where = Where(walked);
    if (node->is_object()) {
      const auto found = node->find(token);
      if (found == node->end()) {
        rule = where + " has no key " + Quote(token);
        return nullptr;
      }
      node = &*found;
    } else if (node->is_array()) {
      const std::optional<std::size_t> index = ArrayIndex(token);
      if (!index) {
        rule = NotAnIndex(where, node->size(), token);
        return nullptr;
      }
      if (*index >= node->size()) {
        rule = where + " is an array of " + std::to_string(node->size()) + " elements and has no element " + Quote(token);
        return nullptr;
      }
      node = &(*node)[*index];
    } else {
      rule = NotAContainer(where, *node);
      return nullptr;
    }
    walked += '/';
    walked += PointerToken(token);
  }
  return node;
}

bool ApplyOverrides(json& scenario, const json& overrides, const std::string& at, ValidationIssues& issues) {
  if (overrides.size() > kMaxOverridesPerRequest) {
    const json count(overrides.size());
    issues.Add(at, "must hold at most " + std::to_string(kMaxOverridesPerRequest) + " overrides", &count);
    return false;
  }
  bool applied = true;
  for (const auto& [pointer, value] : overrides.items()) {
    if (auto rule = ApplyPointerOverride(scenario, pointer, value)) {
      const json key(pointer);
      issues.Add(at + "/" + PointerToken(pointer), *rule, &key);
      applied = false;
    }
  }
  return applied;
}

}  // namespace wmrlab
