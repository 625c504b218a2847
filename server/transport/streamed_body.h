#pragma once
// Response bodies produced piece by piece (a series or an export of millions of samples), so
// that one response never holds more than a few MiB however large the run.
//
// A handler builds a BodyProducer and returns StreamOrBuffer(head, producer). When the HTTP
// session that called the router accepts streamed bodies (it opened a StreamedBodyScope on this
// thread), the producer is handed over: the session writes `head` with chunked transfer
// encoding, then each piece as one chunk, asking for the next piece only once the previous one
// is written (back-pressure) and dropping the producer when the client goes away. Anywhere
// else (a handler called directly by a test or the CLI) the pieces are joined into the body
// at once, which is also what proves that both forms carry the same bytes.
//
// A thread-local scope rather than a new parameter: the router's handler signature, shared by
// every route, stays as it is.

#include <cstddef>
#include <memory>
#include <optional>
#include <string>

#include "server/common/http_types.h"

namespace wmrlab {

class BodyProducer {
 public:
  virtual ~BodyProducer() = default;
  // The next piece of the body (possibly empty), or nullopt when the body is complete. Runs on
  // a request-pool thread; may throw (the session then cuts the connection, so the client sees
  // an incomplete chunked body rather than a wrong complete one).
  virtual std::optional<std::string> Next() = 0;
  // The most bytes this producer held at once (its buffers plus the piece it returned): what
  // bounds one streamed response's memory, for tests and logs.
  virtual std::size_t peak_bytes() const = 0;
};

// Marks the current thread as serving a session that can stream (see above). Not nestable.
class StreamedBodyScope {
 public:
  StreamedBodyScope();
  ~StreamedBodyScope();
  StreamedBodyScope(const StreamedBodyScope&) = delete;
  StreamedBodyScope& operator=(const StreamedBodyScope&) = delete;
  // The producer a handler offered while the scope was open, if any.
  std::shared_ptr<BodyProducer> TakeProducer();

 private:
  friend Response StreamOrBuffer(Response head, std::shared_ptr<BodyProducer> producer);
  std::shared_ptr<BodyProducer> producer_;
};

// `head`: status and headers, no body. Hands `producer` to the open scope (returning `head`
// as is) or, without one, returns `head` with every piece joined into its body.
Response StreamOrBuffer(Response head, std::shared_ptr<BodyProducer> producer);

}  // namespace wmrlab
