#include "sim/text_field.h"

#include <cstdint>

namespace wmrlab {

namespace {

// Decodes UTF-8, counting code points and noting control characters. Returns false on an
// invalid sequence (overlong forms, surrogates and code points past U+10FFFF included).
struct TextScan {
  bool valid_utf8 = true;
  std::size_t code_points = 0;
  bool has_control = false;       // C0 (except tab, CR, LF), DEL or C1
  bool has_line_control = false;  // tab, CR or LF
};

TextScan ScanText(const std::string& text) {
  TextScan scan;
  const auto* bytes = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  std::size_t i = 0;
  while (i < n) {
    const unsigned char lead = bytes[i];
    std::uint32_t code = 0;
    std::size_t length = 0;
    if (lead < 0x80) {
      code = lead;
      length = 1;
    } else if ((lead & 0xE0) == 0xC0) {
      code = lead & 0x1Fu;
      length = 2;
    } else if ((lead & 0xF0) == 0xE0) {
      code = lead & 0x0Fu;
      length = 3;
    } else if ((lead & 0xF8) == 0xF0) {
      code = lead & 0x07u;
      length = 4;
    } else {
      scan.valid_utf8 = false;
      return scan;
    }
    if (i + length > n) {
      scan.valid_utf8 = false;
      return scan;
    }
    for (std::size_t k = 1; k < length; ++k) {
      if ((bytes[i + k] & 0xC0) != 0x80) {
        scan.valid_utf8 = false;
        return scan;
      }
      code = (code << 6) | (bytes[i + k] & 0x3Fu);
    }
    static constexpr std::uint32_t kSmallest[] = {0, 0, 0x80, 0x800, 0x10000};
    if (code < kSmallest[length] || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) {
      scan.valid_utf8 = false;
      return scan;
    }
    if (code == '\t' || code == '\n' || code == '\r') scan.has_line_control = true;
    else if (code < 0x20 || code == 0x7F || (code >= 0x80 && code <= 0x9F)) scan.has_control = true;
    ++scan.code_points;
    i += length;
  }
  return scan;
}

}  // namespace

bool ReadText(const nlohmann::json& value, const std::string& field, std::size_t max_length, bool single_line,
              std::string& target, ValidationIssues& issues) {
  if (!value.is_string()) {
    issues.Add(field, "must be a string", &value);
    return false;
  }
  const auto& text = value.get_ref<const std::string&>();
  const TextScan scan = ScanText(text);
  bool ok = true;
  if (!scan.valid_utf8) {
    issues.Add(field, "must be valid UTF-8", &value);
    ok = false;
  } else {
    if (scan.code_points > max_length) {
      issues.AddRendered(field, "must be at most " + std::to_string(max_length) + " characters",
                         std::to_string(scan.code_points) + " characters");
      ok = false;
    }
    if (scan.has_control || (single_line && scan.has_line_control)) {
      issues.Add(field,
                 single_line ? "must not contain control characters (tab, newline included)"
                             : "must not contain control characters other than tab and newline",
                 &value);
      ok = false;
    }
  }
  if (ok) target = text;
  return ok;
}


}  // namespace wmrlab
