#pragma once
// A thin RAII layer over the SQLite C API. Every return code is checked; a failure becomes a
// SqliteError carrying SQLite's own message (sqlite3_errmsg) and what we were doing, so errors
// surface at the store boundary as exceptions with a readable cause.
//
// A Database is one connection and is used by one thread at a time (the store guards each
// connection with its own mutex); SQLite is opened in multi-thread mode (SQLITE_OPEN_NOMUTEX)
// for that reason.

#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

struct sqlite3;
struct sqlite3_stmt;

namespace wmrlab {

class SqliteError : public std::runtime_error {
 public:
  SqliteError(int code, const std::string& message) : std::runtime_error(message), code_(code) {}
  // The primary result code (SQLITE_BUSY, SQLITE_CONSTRAINT, ...).
  int code() const { return code_; }

 private:
  int code_;
};

class Statement;

class Database {
 public:
  // Opens (creating when asked) the database file at `path`.
  Database(const std::string& path, bool create);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements that return no rows of interest.
  void Execute(std::string_view sql);
  Statement Prepare(std::string_view sql);
  // For a pragma or query that returns one text value (e.g. "PRAGMA journal_mode=WAL").
  std::string QueryText(std::string_view sql);
  std::int64_t QueryInteger(std::string_view sql);

  void SetBusyTimeout(int milliseconds);
  std::int64_t LastInsertRowId() const;
  int Changes() const;
  const std::string& path() const { return path_; }
  sqlite3* raw() const { return db_; }

  // Throws SqliteError when `rc` is not one of the accepted codes.
  void Check(int rc, std::string_view what) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

// A prepared statement. Bind indices are 1-based like SQLite's; column indices 0-based.
class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view text);
  Statement& BindBlob(int index, std::span<const std::byte> blob);
  // Without SQLite's copy: `blob` must stay valid and unchanged until the statement is stepped
  // to its end and reset (or rebound). For the store's large sample blobs.
  Statement& BindBlobNoCopy(int index, std::span<const std::byte> blob);
  Statement& BindNull(int index);
  Statement& Bind(int index, const std::optional<std::int64_t>& value);
  Statement& Bind(int index, const std::optional<std::string>& value);

  // Steps once: true when a row is available, false when the statement is done.
  bool Step();
  // Steps to completion, expecting no rows.
  void Run();
  // Resets for re-execution and clears the bindings.
  void Reset();

  bool IsNull(int column) const;
  std::int64_t Integer(int column) const;
  double Real(int column) const;
  std::string Text(int column) const;
  std::optional<std::string> OptionalText(int column) const;
  std::optional<std::int64_t> OptionalInteger(int column) const;
  // Valid until the next Step/Reset.
  std::span<const std::byte> Blob(int column) const;

 private:
  Database* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;  // for error messages
};

// BEGIN IMMEDIATE ... COMMIT, rolled back if not committed. IMMEDIATE takes the write lock at the
// start, so a writer waits (busy timeout) at BEGIN instead of failing mid-transaction on upgrade.
class WriteTransaction {
 public:
  explicit WriteTransaction(Database& db);
  ~WriteTransaction();
  WriteTransaction(const WriteTransaction&) = delete;
  WriteTransaction& operator=(const WriteTransaction&) = delete;
  void Commit();

 private:
  Database& db_;
  bool done_ = false;
};

// BEGIN (deferred) for a consistent multi-statement read snapshot.
class ReadTransaction {
 public:
  explicit ReadTransaction(Database& db);
  ~ReadTransaction();
  ReadTransaction(const ReadTransaction&) = delete;
  ReadTransaction& operator=(const ReadTransaction&) = delete;

 private:
  Database& db_;
};

}  // namespace wmrlab
