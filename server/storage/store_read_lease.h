#pragma once
// Store's pooled read connection, shared by the files that implement Store
// (server/storage/store.cc, store_series.cc); not part of Store's interface.

#include <memory>
#include <mutex>

#include "server/storage/store.h"

namespace wmrlab {

// A read connection borrowed from the pool and returned on destruction.
class Store::ReadLease {
 public:
  ReadLease(Store& store, std::unique_ptr<Database> db) : store_(store), db_(std::move(db)) {}
  ReadLease(ReadLease&& other) noexcept : store_(other.store_), db_(std::move(other.db_)) {}
  ~ReadLease() {
    if (!db_) return;
    std::lock_guard lock(store_.readers_mutex_);
    constexpr std::size_t kMaxIdleReaders = 4;
    if (store_.idle_readers_.size() < kMaxIdleReaders) store_.idle_readers_.push_back(std::move(db_));
  }
  Database& operator*() { return *db_; }

 private:
  Store& store_;
  std::unique_ptr<Database> db_;
};

}  // namespace wmrlab
