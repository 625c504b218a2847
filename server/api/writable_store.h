#pragma once
// The one check every HTTP route that makes the store grow calls first: while the store refuses
// writes (a full disk, or at its --max-store-bytes cap: Store::WriteRefusal, which probes a
// refusing store at most every kProbeInterval), such a route answers 507
// {"error": {"code": "storage_full", "message": <why, with the figures>, ...}} and changes
// nothing. Reads, stop, cancel and delete never call it: they must keep working on a full disk
// (a delete is how space comes back).

#include "server/api/api_routes.h"

namespace wmrlab {

// Throws ApiError 507 "storage_full" when context.store refuses writes; nothing without a store.
void RequireWritableStore(const ApiContext& context);

}  // namespace wmrlab
