// Store's size and write state: the size cap, the refusal of new work when the store cannot
// write or is over its cap, the probe that finds it writable again, and the reserve file.

#include "server/storage/store_space.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "server/storage/store.h"

namespace wmrlab {
namespace {

// Room kept beside the store for a full disk: a file of kReserveBytes, deleted when a write
// fails for lack of space, so that the final records of the runs it ends, deletes and the
// probe's commit can still be written; made again once the store can write.
constexpr std::uintmax_t kReserveBytes = std::uintmax_t{512} << 10;

std::string ReservePath(const std::string& store_path) { return store_path + "-reserve"; }

}  // namespace

void KeepStoreReserve(const std::string& store_path) {
  const std::string path = ReservePath(store_path);
  std::error_code ec;
  if (std::filesystem::file_size(path, ec) == kReserveBytes && !ec) return;
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    const std::string block(std::size_t{64} << 10, '\0');  // written, not sparse: the blocks are really held
    for (std::uintmax_t written = 0; out && written < kReserveBytes; written += block.size())
      out.write(block.data(), static_cast<std::streamsize>(block.size()));
    out.flush();
    if (out) return;
  }
  std::filesystem::remove(path, ec);  // a partial reserve holds space nobody counts on
}

void ReleaseStoreReserve(const std::string& store_path) {
  std::error_code ec;
  std::filesystem::remove(ReservePath(store_path), ec);
}

void Store::SetMaxBytes(std::int64_t max_bytes) {
  max_bytes_.store(std::max<std::int64_t>(max_bytes, 0));
  MeasureSize();
}

std::int64_t Store::MeasureSize() {
  std::int64_t size = 0;
  try {
    std::lock_guard lock(write_mutex_);
    const std::int64_t pages = writer_->QueryInteger("PRAGMA page_count");
    const std::int64_t free_pages = writer_->QueryInteger("PRAGMA freelist_count");
    size = std::max<std::int64_t>(pages - free_pages, 0) * writer_->QueryInteger("PRAGMA page_size");
  } catch (const std::exception&) {
    return last_size_.load();  // keep the last figure; a failing disk is reported by the writes
  }
  std::error_code ec;
  const auto wal = std::filesystem::file_size(path_ + "-wal", ec);
  if (!ec) size += static_cast<std::int64_t>(wal);
  last_size_.store(size);
  const std::int64_t cap = max_bytes_.load();
  over_cap_.store(cap > 0 && size >= cap);
  return size;
}

void Store::MarkCannotWrite(const std::string& reason) {
  std::lock_guard lock(state_mutex_);
  if (!cannot_write_.load()) {
    std::fprintf(stderr, "wmrlab store: cannot write, refusing new work: %s\n", reason.c_str());
    ReleaseStoreReserve(path_);  // room for the final records, deletes and the probe
  }
  cannot_write_reason_ = reason;
  cannot_write_.store(true);
  last_probe_ = std::chrono::steady_clock::now();
}

std::string Store::write_state() const {
  if (cannot_write_.load()) return "storage_full";
  if (over_cap_.load()) return "over_size_cap";
  return "ok";
}

std::optional<std::string> Store::WriteRefusal(bool probe) {
  if (probe && (cannot_write_.load() || over_cap_.load())) {
    bool due = false;
    {
      std::lock_guard lock(state_mutex_);
      const auto now = std::chrono::steady_clock::now();
      due = now - last_probe_ >= kProbeInterval;
      if (due) last_probe_ = now;
    }
    if (due) {
      if (over_cap_.load()) MeasureSize();
      if (cannot_write_.load()) ProbeNow();
    }
  }
  if (cannot_write_.load()) {
    std::lock_guard lock(state_mutex_);
    return "the store cannot write (" + cannot_write_reason_ + "); free space on its file system (" + path_ +
           ") or delete runs";
  }
  if (over_cap_.load())
    return "the store holds " + std::to_string(last_size_.load()) + " bytes, at or above its cap of " +
           std::to_string(max_bytes_.load()) + " bytes (--max-store-bytes); delete runs to make room";
  return std::nullopt;
}

bool Store::ProbeWritable() {
  if (!cannot_write_.load()) return true;
  {
    std::lock_guard lock(state_mutex_);
    last_probe_ = std::chrono::steady_clock::now();
  }
  return ProbeNow();
}

bool Store::ProbeNow() {
  std::error_code ec;
  const std::filesystem::path directory = std::filesystem::absolute(path_, ec).parent_path();
  const auto space = std::filesystem::space(directory, ec);
  if (ec) return false;
  try {
    std::lock_guard lock(write_mutex_);
    // Room = the file system's free space plus the store's own free pages (a delete frees
    // pages inside the file, which new samples reuse), beyond the reserve it must take back.
    const auto free_pages = static_cast<std::uintmax_t>(
        writer_->QueryInteger("PRAGMA freelist_count") * writer_->QueryInteger("PRAGMA page_size"));
    if (space.available + free_pages < static_cast<std::uintmax_t>(kProbeFreeBytes) + kReserveBytes) return false;
    WriteTransaction transaction(*writer_);
    // Rewriting the header's user_version dirties one page: the smallest write that must reach
    // the WAL, so a commit proves the file system takes writes again.
    const std::int64_t version = writer_->QueryInteger("PRAGMA user_version");
    writer_->Execute("PRAGMA user_version = " + std::to_string(version));
    transaction.Commit();
  } catch (const std::exception&) {
    return false;
  }
  KeepStoreReserve(path_);
  {
    std::lock_guard lock(state_mutex_);
    cannot_write_reason_.clear();
    cannot_write_.store(false);
  }
  std::fprintf(stderr, "wmrlab store: writable again\n");
  return true;
}

}  // namespace wmrlab
