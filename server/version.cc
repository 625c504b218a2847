#include "server/version.h"

namespace wmrlab {

std::string CodeVersion() { return std::string(WMRLAB_VERSION) + "+" + WMRLAB_GIT_REVISION; }

}  // namespace wmrlab
