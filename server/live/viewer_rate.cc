#include "server/live/viewer_rate.h"

#include <cmath>
#include <cstdlib>

#include "server/common/json_response.h"
#include "server/live/broadcaster.h"

namespace wmrlab {

double ParseViewerRate(const std::optional<std::string>& text) {
  if (!text) return kDefaultViewerRate;
  char* end = nullptr;
  const double rate = std::strtod(text->c_str(), &end);
  if (text->empty() || end != text->c_str() + text->size() || !std::isfinite(rate) || rate < kMinViewerRate ||
      rate > kMaxViewerRate)
    throw ApiError(http::status::bad_request, "invalid_parameter",
                   "rate must be a number of Hz from 0.1 to 120, got " + Quoted(*text), "rate");
  return rate;
}

}  // namespace wmrlab
