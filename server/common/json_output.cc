#include "server/common/json_output.h"

#include <charconv>
#include <cmath>
#include <cstring>

#include "server/common/json_number.h"

namespace wmrlab {

std::string_view NonFiniteText(double value) {
  if (std::isnan(value)) return "NaN";
  return value > 0 ? "Infinity" : "-Infinity";
}

char* WriteJsonNumber(char* out, double value) {
  if (!std::isfinite(value)) {
    const std::string_view text = NonFiniteText(value);
    *out++ = '"';
    std::memcpy(out, text.data(), text.size());
    out += text.size();
    *out++ = '"';
    return out;
  }
  if (value == 0 && std::signbit(value)) {
    std::memcpy(out, "-0.0", 4);
    return out + 4;
  }
  return std::to_chars(out, out + kMaxJsonNumberChars, value).ptr;
}

void AppendJsonNumberText(std::string& out, std::span<const double> values, bool& first) {
  if (values.empty()) return;
  const std::size_t start = out.size();
  out.resize(start + values.size() * (kMaxJsonNumberChars + 1));
  char* const begin = out.data() + start;
  char* cursor = begin;
  std::size_t i = 0;
  if (first) {
    cursor = WriteJsonNumber(cursor, values[0]);
    first = false;
    i = 1;
  }
  for (; i < values.size(); ++i) {
    *cursor++ = ',';
    cursor = WriteJsonNumber(cursor, values[i]);
  }
  out.resize(start + static_cast<std::size_t>(cursor - begin));
}

bool HasNonFinite(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::number_float:
      return !std::isfinite(value.get<double>());
    case nlohmann::json::value_t::object:
    case nlohmann::json::value_t::array:
      for (const auto& item : value)
        if (HasNonFinite(item)) return true;
      return false;
    default:
      return false;
  }
}

nlohmann::json NonFiniteAsText(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::number_float: {
      const double number = value.get<double>();
      return std::isfinite(number) ? value : nlohmann::json(std::string(NonFiniteText(number)));
    }
    case nlohmann::json::value_t::object: {
      nlohmann::json out = nlohmann::json::object();
      for (const auto& [key, item] : value.items()) out[key] = NonFiniteAsText(item);
      return out;
    }
    case nlohmann::json::value_t::array: {
      nlohmann::json out = nlohmann::json::array();
      for (const auto& item : value) out.push_back(NonFiniteAsText(item));
      return out;
    }
    default:
      return value;
  }
}

std::optional<double> StoredNumber(const nlohmann::json& value) {
  if (value.is_number()) return value.get<double>();
  if (!value.is_string()) return std::nullopt;
  const auto& text = value.get_ref<const std::string&>();
  if (text == "NaN") return std::nan("");
  if (text == "Infinity") return HUGE_VAL;
  if (text == "-Infinity") return -HUGE_VAL;
  return std::nullopt;
}

std::string DumpJson(const nlohmann::json& value, int indent) {
  constexpr auto kReplace = nlohmann::json::error_handler_t::replace;
  // The copy is made only when there is something to replace (large documents rarely have).
  if (!HasNonFinite(value)) return value.dump(indent, ' ', false, kReplace);
  return NonFiniteAsText(value).dump(indent, ' ', false, kReplace);
}

}  // namespace wmrlab
