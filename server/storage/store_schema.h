#pragma once
// The store's SQLite schema and its migrations (PRAGMA user_version counts them).

#include "server/storage/sqlite_handle.h"

namespace wmrlab {

// Brings the database to kStoreSchemaVersion (server/storage/store.h), one migration per
// transaction; throws StoreError for a file newer than this build.
void MigrateStoreSchema(Database& db);

}  // namespace wmrlab
