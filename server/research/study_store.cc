#include "server/research/study_store.h"

#include "server/storage/stored_json.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

constexpr const char* kColumns = "id, name, reduced, status, message, created_at, ended_at, batch_ids, verdict, report";

StudyRecord Read(const Statement& select) {
  StudyRecord record;
  record.id = select.Integer(0);
  record.name = select.Text(1);
  record.reduced = select.Integer(2) != 0;
  record.status = select.Text(3);
  record.message = select.Text(4);
  record.created_at_ms = select.Integer(5);
  record.ended_at_ms = select.OptionalInteger(6);
  const json ids = ParseStored(select.OptionalText(7));
  if (ids.is_array())
    for (const auto& id : ids)
      if (id.is_number_integer()) record.batch_ids.push_back(id.get<std::int64_t>());
  record.verdict = select.OptionalText(8).value_or("");
  record.report = ParseStored(select.OptionalText(9));
  return record;
}

}  // namespace

std::int64_t StudyStore::Create(const std::string& name, bool reduced, const std::vector<std::int64_t>& batch_ids) {
  std::int64_t id = 0;
  store_.Write([&](Database& db) {
    Statement insert(db, "INSERT INTO studies (name, reduced, status, created_at, batch_ids) VALUES (?1, ?2, 'running', ?3, ?4)");
    insert.Bind(1, std::string_view(name))
        .Bind(2, std::int64_t{reduced ? 1 : 0})
        .Bind(3, UnixMillisNow())
        .Bind(4, std::string_view(DumpForStorage(json(batch_ids))))
        .Run();
    id = db.LastInsertRowId();
  });
  return id;
}

void StudyStore::End(std::int64_t id, const std::string& status, const std::string& message, const json& report,
                     const std::map<std::string, std::string>& files) {
  store_.Write([&](Database& db) {
    Statement update(db, "UPDATE studies SET status = ?2, message = ?3, ended_at = ?4, verdict = ?5, report = ?6, files = ?7 "
                         "WHERE id = ?1");
    update.Bind(1, id).Bind(2, std::string_view(status)).Bind(3, std::string_view(message)).Bind(4, UnixMillisNow());
    if (report.is_object()) {
      update.Bind(5, std::string_view(report.value("verdict", std::string())))
          .Bind(6, std::string_view(DumpForStorage(report)))
          .Bind(7, std::string_view(DumpForStorage(json(files))));
    } else {
      update.BindNull(5).BindNull(6).BindNull(7);
    }
    update.Run();
  });
}

std::optional<StudyRecord> StudyStore::Get(std::int64_t id, bool with_files) {
  std::optional<StudyRecord> found;
  store_.Read([&](Database& db) {
    Statement select(db, std::string("SELECT ") + kColumns + ", files FROM studies WHERE id = ?1");
    select.Bind(1, id);
    if (!select.Step()) return;
    found = Read(select);
    if (with_files) {
      const json files = ParseStored(select.OptionalText(10));
      if (files.is_object())
        for (const auto& [name, text] : files.items())
          if (text.is_string()) found->files[name] = text.get<std::string>();
    }
  });
  return found;
}

std::vector<StudyRecord> StudyStore::List(int limit, int offset) {
  std::vector<StudyRecord> list;
  store_.Read([&](Database& db) {
    Statement select(db, std::string("SELECT ") + kColumns + " FROM studies ORDER BY id DESC LIMIT ?1 OFFSET ?2");
    select.Bind(1, std::int64_t{limit}).Bind(2, std::int64_t{offset});
    while (select.Step()) list.push_back(Read(select));
  });
  return list;
}

std::vector<StudyRecord> StudyStore::LatestEnded() {
  std::vector<StudyRecord> list;
  store_.Read([&](Database& db) {
    Statement select(db, std::string("SELECT ") + kColumns +
                             " FROM studies WHERE id IN (SELECT MAX(id) FROM studies WHERE report IS NOT NULL "
                             "GROUP BY name, reduced) ORDER BY name, reduced");
    while (select.Step()) list.push_back(Read(select));
  });
  return list;
}

int StudyStore::MarkInterrupted() {
  int changed = 0;
  store_.Write([&](Database& db) {
    Statement update(db, "UPDATE studies SET status = 'interrupted', message = 'the server stopped before it ended', "
                         "ended_at = ?1 WHERE status = 'running'");
    update.Bind(1, UnixMillisNow()).Run();
    changed = db.Changes();
  });
  return changed;
}

}  // namespace wmrlab
