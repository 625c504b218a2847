#include "server/scenarios/json_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

namespace wmrlab {

nlohmann::json ParseJsonText(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& error) {
    // nlohmann's message reads "[json.exception.parse_error.101] parse error at line 3,
    // column 7: syntax error ..."; the bracketed id means nothing to a user.
    std::string message = error.what();
    if (const auto close = message.find("] "); message.rfind("[json.exception.", 0) == 0 && close != std::string::npos)
      message.erase(0, close + 2);
    throw InputError(source + ": not valid JSON: " + message);
  }
}

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  const std::string source = path.string();
  std::error_code code;
  if (std::filesystem::is_directory(path, code)) throw InputError(source + ": is a directory, not a JSON file");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(source + ": cannot open: " + std::strerror(errno));
  const auto size = std::filesystem::file_size(path, code);
  if (!code && size > kMaxJsonFileBytes)
    throw InputError(source + ": is " + std::to_string(size) + " bytes, larger than the " +
                     std::to_string(kMaxJsonFileBytes >> 20) + " MiB a scenario file may have");
  // Read in chunks up to one byte past the cap: pipes and /proc files report no size.
  std::string text;
  char chunk[1 << 16];
  while (text.size() <= kMaxJsonFileBytes && file.read(chunk, sizeof chunk).gcount() > 0)
    text.append(chunk, static_cast<std::size_t>(file.gcount()));
  if (file.bad()) throw InputError(source + ": cannot read: " + std::strerror(errno));
  if (text.size() > kMaxJsonFileBytes)
    throw InputError(source + ": is larger than the " + std::to_string(kMaxJsonFileBytes >> 20) +
                     " MiB a scenario file may have");
  return ParseJsonText(text, source);
}

}  // namespace wmrlab
