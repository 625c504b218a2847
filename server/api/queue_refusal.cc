#include "server/api/queue_refusal.h"

#include <string>

#include "server/common/json_response.h"

namespace wmrlab {

Response TooManyQueuedResponse(const QueueFullError& error) {
  Response response = ErrorResponse(http::status::too_many_requests, "too_many_queued", error.what(), {},
                                    "retry after the number of seconds in Retry-After");
  response.set(http::field::retry_after, std::to_string(error.retry_after_seconds()));
  return response;
}

}  // namespace wmrlab
