#include "server/common/version.h"

#include "wmrlab_git_revision.h"  // generated at build time (cmake/write_git_revision.cmake)

namespace wmrlab {

std::string CodeVersion() { return std::string(WMRLAB_VERSION) + "+" + WMRLAB_GIT_REVISION; }

}  // namespace wmrlab
