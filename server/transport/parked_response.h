#pragma once
// Responses that wait for something to happen (GET /api/runs/{id}?wait=S answers when the run
// ends) without a thread waiting with them. A handler builds a ParkedResponse and returns
// ParkOrWait(parked). When the HTTP session that called the router can park (it opened a
// ParkedResponseScope on this thread), the request is parked: the session holds it with a timer
// at its deadline and no thread, and asks for the answer (on its request pool) at the first of
// the wake-up, the deadline or the server stopping. Anywhere else (a handler called directly by
// a test) the calling thread waits for the same three, so both forms give the same answer.
//
// The same thread-local scope as server/transport/streamed_body.h, for the same reason: the
// router's handler signature stays as it is.

#include <chrono>
#include <functional>
#include <memory>

#include "server/common/http_types.h"

namespace wmrlab {

class ParkedResponse {
 public:
  virtual ~ParkedResponse() = default;
  // Hands over the wake-up: `wake` (callable from any thread, any number of times; the first
  // counts) says the answer is ready. Called once; may call `wake` at once if it already is.
  virtual void Arm(std::function<void()> wake) = 0;
  // No more wake-ups are wanted (idempotent); called before Answer.
  virtual void Disarm() = 0;
  // The answer, now: after a wake-up, at the deadline, or when the server stops. Runs on a
  // request-pool thread; never throws (an error is an error response).
  virtual Response Answer() = 0;
  // When the session stops waiting and answers anyway.
  virtual std::chrono::steady_clock::time_point deadline() const = 0;
};

// Marks the current thread as serving a session that can park a request. Not nestable.
class ParkedResponseScope {
 public:
  ParkedResponseScope();
  ~ParkedResponseScope();
  ParkedResponseScope(const ParkedResponseScope&) = delete;
  ParkedResponseScope& operator=(const ParkedResponseScope&) = delete;
  // The response a handler parked while the scope was open, if any.
  std::shared_ptr<ParkedResponse> TakeParked();

 private:
  friend Response ParkOrWait(std::shared_ptr<ParkedResponse> parked);
  std::shared_ptr<ParkedResponse> parked_;
};

// Hands `parked` to the open scope (the Response returned then is empty and discarded: the
// session sends the parked answer when it wakes) or,
// without one, waits on this thread for its wake-up or deadline and returns its answer.
Response ParkOrWait(std::shared_ptr<ParkedResponse> parked);

}  // namespace wmrlab
