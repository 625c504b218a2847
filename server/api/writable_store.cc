#include "server/api/writable_store.h"

namespace wmrlab {

void RequireWritableStore(const ApiContext& context) {
  if (!context.store) return;
  if (auto refusal = context.store->WriteRefusal())
    throw ApiError(http::status::insufficient_storage, "storage_full", *refusal, std::nullopt,
                   "GET /api/health shows the store's state; new work is accepted again once there is room");
}

}  // namespace wmrlab
