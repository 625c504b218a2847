#pragma once
// The room a store keeps for a full disk (a reserve file beside it) and the size cap; Store's
// size, refusal and probe members are implemented with them in server/storage/store_space.cc.

#include <string>

namespace wmrlab {

// Makes sure the reserve file beside the store (store_path + "-reserve") holds its full size;
// a reserve that cannot be written whole is removed.
void KeepStoreReserve(const std::string& store_path);
// Deletes the reserve: room for the final records, deletes and the probe's commit.
void ReleaseStoreReserve(const std::string& store_path);

}  // namespace wmrlab
