#pragma once
// `wmrlab merge --into STORE.db SHARD.db... [--force] [--quiet]`: merges the store files of a
// batch's shards (`wmrlab batch --shard i/N`) into a store, which a running server may be using
// (server/storage/store_merge.h; docs/scale-out.md). Each shard is checked (integrity_check,
// schema version, which batch and code version it holds) and merged in its own transaction;
// merging one twice changes nothing. One line per shard on stderr, a JSON summary on stdout
// (runs copied, runs/s).
//
// Exit status: 0 every shard merged, 1 some refused or failed (the others are merged), 2 bad
// usage.

#include <ostream>
#include <span>
#include <string>

namespace wmrlab {

int MergeCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err);

}  // namespace wmrlab
