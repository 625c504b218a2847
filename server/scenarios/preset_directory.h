#pragma once
// Where the presets live, in order: the environment variable WMRLAB_PRESETS_DIR (when set and
// non-empty, used as given even if missing, so a typo is reported rather than silently
// skipped), <directory of the executable>/../presets (an install, or the build tree next to
// the sources), then the source tree the program was built from.

#include <filesystem>

namespace wmrlab {

std::filesystem::path FindPresetsDirectory();

}  // namespace wmrlab
