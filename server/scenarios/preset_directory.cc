#include "server/scenarios/preset_directory.h"

#include <cstdlib>
#include <system_error>
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {

std::filesystem::path FindPresetsDirectory() {
  if (const char* from_environment = std::getenv("WMRLAB_PRESETS_DIR"); from_environment && *from_environment)
    return from_environment;
  std::error_code code;
  const auto executable = std::filesystem::read_symlink("/proc/self/exe", code);
  if (!code) {
    const auto beside = executable.parent_path().parent_path() / "presets";
    if (std::filesystem::is_directory(beside, code)) return beside;
  }
  return std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets";
}

}  // namespace wmrlab
