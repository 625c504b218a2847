#include "server/transport/streamed_body.h"

namespace wmrlab {
namespace {

thread_local StreamedBodyScope* current_scope = nullptr;

}  // namespace

StreamedBodyScope::StreamedBodyScope() { current_scope = this; }

StreamedBodyScope::~StreamedBodyScope() {
  if (current_scope == this) current_scope = nullptr;
}

std::shared_ptr<BodyProducer> StreamedBodyScope::TakeProducer() { return std::move(producer_); }

Response StreamOrBuffer(Response head, std::shared_ptr<BodyProducer> producer) {
  if (current_scope) {
    current_scope->producer_ = std::move(producer);
    return head;
  }
  std::string body;
  while (auto piece = producer->Next()) body += *piece;
  head.body() = std::move(body);
  head.prepare_payload();
  return head;
}

}  // namespace wmrlab
