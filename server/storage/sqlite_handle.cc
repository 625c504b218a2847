#include "server/storage/sqlite_handle.h"

#include <cstdint>
#include <limits>

#include <sqlite3.h>

namespace wmrlab {
namespace {

// SQLITE_TRANSIENT is a macro with an old-style cast; this is the same value, spelled for
// -Wold-style-cast. It tells SQLite to copy bound text and blobs, so a binding never dangles.
const sqlite3_destructor_type kCopyOnBind = reinterpret_cast<sqlite3_destructor_type>(static_cast<std::intptr_t>(-1));

std::string Describe(sqlite3* db, int rc, std::string_view what) {
  std::string message = "sqlite: ";
  message += what;
  message += ": ";
  // sqlite3_errmsg describes the most recent failure on this connection; fall back to the
  // generic text for the code when the connection could not be opened at all.
  message += db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  message += " (code " + std::to_string(rc) + ")";
  return message;
}

int ToInt(std::size_t size, std::string_view what) {
  if (size > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw SqliteError(SQLITE_TOOBIG, std::string("sqlite: ") + std::string(what) + ": value too large");
  return static_cast<int>(size);
}

}  // namespace

Database::Database(const std::string& path, bool create) : path_(path) {
  int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX;
  if (create) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string message = Describe(db_, rc, "open " + path);
    sqlite3_close(db_);  // sqlite3_open_v2 may allocate a handle even on failure
    db_ = nullptr;
    throw SqliteError(rc, message);
  }
  // Extended codes give e.g. SQLITE_CONSTRAINT_FOREIGNKEY in messages; code() keeps the primary.
  sqlite3_extended_result_codes(db_, 1);
}

Database::~Database() {
  // Every Statement is finalized before its Database goes (they are scoped inside store calls),
  // so close cannot report SQLITE_BUSY here; close_v2 would defer it anyway.
  sqlite3_close_v2(db_);
}

void Database::Check(int rc, std::string_view what) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  throw SqliteError(rc & 0xFF, Describe(db_, rc, what));
}

void Database::Execute(std::string_view sql) {
  char* error = nullptr;
  const std::string text(sql);
  const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &error);
  if (rc != SQLITE_OK) {
    std::string message = "sqlite: exec \"" + text.substr(0, 120) + "\": " + (error ? error : sqlite3_errstr(rc)) +
                          " (code " + std::to_string(rc) + ")";
    sqlite3_free(error);
    throw SqliteError(rc & 0xFF, message);
  }
}

Statement Database::Prepare(std::string_view sql) { return Statement(*this, sql); }

std::string Database::QueryText(std::string_view sql) {
  Statement statement(*this, sql);
  if (!statement.Step()) throw SqliteError(SQLITE_ERROR, "sqlite: \"" + std::string(sql) + "\" returned no row");
  return statement.Text(0);
}

std::int64_t Database::QueryInteger(std::string_view sql) {
  Statement statement(*this, sql);
  if (!statement.Step()) throw SqliteError(SQLITE_ERROR, "sqlite: \"" + std::string(sql) + "\" returned no row");
  return statement.Integer(0);
}

void Database::SetBusyTimeout(int milliseconds) { Check(sqlite3_busy_timeout(db_, milliseconds), "busy_timeout"); }

std::int64_t Database::LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }

int Database::Changes() const { return sqlite3_changes(db_); }

Statement::Statement(Database& db, std::string_view sql) : db_(&db), sql_(sql) {
  const int rc = sqlite3_prepare_v2(db.raw(), sql_.data(), ToInt(sql_.size(), "prepare"), &stmt_, nullptr);
  if (rc != SQLITE_OK) {
    sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    db.Check(rc, "prepare \"" + sql_.substr(0, 120) + "\"");
  }
}

Statement::Statement(Statement&& other) noexcept : db_(other.db_), stmt_(other.stmt_), sql_(std::move(other.sql_)) {
  other.stmt_ = nullptr;
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::Bind(int index, std::int64_t value) {
  db_->Check(sqlite3_bind_int64(stmt_, index, value), "bind");
  return *this;
}

Statement& Statement::Bind(int index, double value) {
  db_->Check(sqlite3_bind_double(stmt_, index, value), "bind");
  return *this;
}

Statement& Statement::Bind(int index, std::string_view text) {
  db_->Check(sqlite3_bind_text(stmt_, index, text.data(), ToInt(text.size(), "bind"), kCopyOnBind), "bind");
  return *this;
}

Statement& Statement::BindBlob(int index, std::span<const std::byte> blob) {
  db_->Check(sqlite3_bind_blob(stmt_, index, blob.data(), ToInt(blob.size(), "bind"), kCopyOnBind), "bind");
  return *this;
}

Statement& Statement::BindBlobNoCopy(int index, std::span<const std::byte> blob) {
  // SQLITE_STATIC (a null destructor): SQLite reads the caller's bytes in place.
  db_->Check(sqlite3_bind_blob(stmt_, index, blob.data(), ToInt(blob.size(), "bind"), nullptr), "bind");
  return *this;
}

Statement& Statement::BindNull(int index) {
  db_->Check(sqlite3_bind_null(stmt_, index), "bind");
  return *this;
}

Statement& Statement::Bind(int index, const std::optional<std::int64_t>& value) {
  return value ? Bind(index, *value) : BindNull(index);
}

Statement& Statement::Bind(int index, const std::optional<std::string>& value) {
  return value ? Bind(index, std::string_view(*value)) : BindNull(index);
}

bool Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_->Check(rc, "step \"" + sql_.substr(0, 120) + "\"");
  return false;
}

void Statement::Run() {
  while (Step()) {
  }
}

void Statement::Reset() {
  // sqlite3_reset returns the error of the last step, which Step already reported.
  sqlite3_reset(stmt_);
  db_->Check(sqlite3_clear_bindings(stmt_), "clear_bindings");
}

bool Statement::IsNull(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }

std::int64_t Statement::Integer(int column) const { return sqlite3_column_int64(stmt_, column); }

double Statement::Real(int column) const { return sqlite3_column_double(stmt_, column); }

std::string Statement::Text(int column) const {
  const unsigned char* text = sqlite3_column_text(stmt_, column);
  const int size = sqlite3_column_bytes(stmt_, column);
  if (!text) return {};
  return std::string(reinterpret_cast<const char*>(text), static_cast<std::size_t>(size));
}

std::optional<std::string> Statement::OptionalText(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Text(column);
}

std::optional<std::int64_t> Statement::OptionalInteger(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Integer(column);
}

std::span<const std::byte> Statement::Blob(int column) const {
  const void* data = sqlite3_column_blob(stmt_, column);
  const int size = sqlite3_column_bytes(stmt_, column);
  if (!data || size <= 0) return {};
  return {static_cast<const std::byte*>(data), static_cast<std::size_t>(size)};
}

WriteTransaction::WriteTransaction(Database& db) : db_(db) { db_.Execute("BEGIN IMMEDIATE"); }

WriteTransaction::~WriteTransaction() {
  if (done_) return;
  // Rolling back cannot usefully throw from a destructor; if it fails the connection is already
  // outside a transaction (SQLite rolls back itself on some errors).
  sqlite3_exec(db_.raw(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void WriteTransaction::Commit() {
  db_.Execute("COMMIT");
  done_ = true;
}

ReadTransaction::ReadTransaction(Database& db) : db_(db) { db_.Execute("BEGIN"); }

ReadTransaction::~ReadTransaction() { sqlite3_exec(db_.raw(), "COMMIT", nullptr, nullptr, nullptr); }

}  // namespace wmrlab
