#pragma once
// Reading JSON documents from files with messages a user can act on: which file, and for a
// syntax error the line and column.

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace wmrlab {

// A file that cannot be used as asked (missing, unreadable, too big, not JSON, unknown preset).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Scenario files are a few kilobytes; the cap keeps a wrong path (a log, a core file) from
// being read whole into memory.
inline constexpr std::size_t kMaxJsonFileBytes = std::size_t{16} << 20;

// Throws InputError: "<path>: cannot open: <reason>", "<path>: not valid JSON: parse error at
// line 3, column 7: ...".
nlohmann::json ReadJsonFile(const std::filesystem::path& path);

// Parses `text` (named `source` in messages) as strict JSON (no comments); throws InputError.
nlohmann::json ParseJsonText(const std::string& text, const std::string& source);

}  // namespace wmrlab
