#pragma once
// The code version stored with every run, so a stored result can be traced to its source.

#include <string>

namespace wmrlab {

// "0.1.0+<git describe>[-dirty]" of the build, or of $WMRLAB_GIT_REVISION when set (a Docker
// build has no .git); "0.1.0+unknown" outside a checkout.
std::string CodeVersion();

}  // namespace wmrlab
