#pragma once
// The `?rate=` of a live viewer's upgrade (/ws/runs/{id} and /foxglove): sample frames per second
// of wall time, one rule for both endpoints.

#include <optional>
#include <string>

namespace wmrlab {

// kDefaultViewerRate when absent; otherwise a number of Hz in [kMinViewerRate, kMaxViewerRate]
// (server/live/broadcaster.h), else ApiError 400 invalid_parameter naming `rate`.
double ParseViewerRate(const std::optional<std::string>& text);

}  // namespace wmrlab
