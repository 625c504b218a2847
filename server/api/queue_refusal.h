#pragma once
// The answer to a submission refused because the queue is full (server/live/run_manager.h's
// QueueFullError): 429 too_many_queued, the cap in the message, and a Retry-After header with
// the server's estimate, in seconds, of when a place will be free. No field of the request is at
// fault, so error.field is null.

#include "server/common/http_types.h"
#include "server/live/run_manager.h"

namespace wmrlab {

Response TooManyQueuedResponse(const QueueFullError& error);

}  // namespace wmrlab
