#include "server/storage/run_metadata.h"

#include <algorithm>
#include <set>

#include "server/storage/store.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

std::string Shown(const json& value) {
  std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  if (text.size() > 80) text = text.substr(0, 77) + "...";
  return text;
}

}  // namespace

bool IsValidRunTag(const std::string& tag) {
  if (tag.empty() || tag.size() > kMaxRunTagBytes) return false;
  return std::all_of(tag.begin(), tag.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
           c == ':' || c == '-';
  });
}

std::optional<RunLabelProblem> ParseRunLabels(const json& body, RunLabels& labels) {
  if (body.contains("name")) {
    const json& name = body["name"];
    if (!name.is_string() || name.get<std::string>().empty() || name.get<std::string>().size() > kMaxRunNameBytes)
      return RunLabelProblem{"/name", "name " + Shown(name) + " is not a run name",
                             "a string of 1 to " + std::to_string(kMaxRunNameBytes) + " characters"};
    labels.name = name.get<std::string>();
  }
  if (body.contains("tags")) {
    const json& tags = body["tags"];
    if (!tags.is_array() || tags.size() > kMaxRunTags)
      return RunLabelProblem{"/tags", "tags " + Shown(tags) + " is not a tag list",
                             "an array of at most " + std::to_string(kMaxRunTags) + " strings"};
    std::vector<std::string> list;
    std::set<std::string> seen;
    for (std::size_t i = 0; i < tags.size(); ++i) {
      const std::string at = "/tags/" + std::to_string(i);
      if (!tags[i].is_string() || !IsValidRunTag(tags[i].get<std::string>()))
        return RunLabelProblem{at, "tag " + Shown(tags[i]) + " is not a tag",
                               "1 to " + std::to_string(kMaxRunTagBytes) + " characters of A-Z a-z 0-9 _ . : -"};
      if (!seen.insert(tags[i].get<std::string>()).second)
        return RunLabelProblem{at, "tag " + Shown(tags[i]) + " is listed twice", "each tag once"};
      list.push_back(tags[i].get<std::string>());
    }
    labels.tags = std::move(list);
  }
  if (body.contains("note")) {
    const json& note = body["note"];
    if (!note.is_string() || note.get<std::string>().size() > kMaxRunNoteBytes)
      return RunLabelProblem{"/note", "note " + Shown(note) + " is not a note",
                             "a string of at most " + std::to_string(kMaxRunNoteBytes) + " characters"};
    labels.note = note.get<std::string>();
  }
  return std::nullopt;
}

std::string ContainsPattern(const std::string& text) {
  std::string pattern = "%";
  for (char c : text) {
    if (c == '%' || c == '_' || c == '\\') pattern += '\\';
    pattern += c;
  }
  return pattern + "%";
}

void InsertRunTags(Database& db, std::int64_t run_id, const std::vector<std::string>& tags) {
  if (tags.empty()) return;
  Statement insert(db, "INSERT OR IGNORE INTO run_tags (run_id, tag) VALUES (?1, ?2)");
  for (std::size_t i = 0; i < tags.size(); ++i) {
    if (i > 0) insert.Reset();
    insert.Bind(1, run_id).Bind(2, std::string_view(tags[i])).Run();
  }
}

std::vector<std::string> ReadRunTags(Database& db, std::int64_t run_id) {
  Statement select(db, "SELECT tag FROM run_tags WHERE run_id = ?1 ORDER BY tag");
  select.Bind(1, run_id);
  std::vector<std::string> tags;
  while (select.Step()) tags.push_back(select.Text(0));
  return tags;
}

bool UpdateRunLabels(Store& store, std::int64_t run_id, const RunLabels& labels) {
  bool found = false;
  store.Write([&](Database& db) {
    Statement exists(db, "SELECT 1 FROM runs WHERE id = ?1");
    exists.Bind(1, run_id);
    found = exists.Step();
    if (!found) return;
    if (labels.name) {
      Statement update(db, "UPDATE runs SET name = ?2 WHERE id = ?1");
      update.Bind(1, run_id).Bind(2, std::string_view(*labels.name)).Run();
    }
    if (labels.note) {
      Statement update(db, "UPDATE runs SET note = ?2 WHERE id = ?1");
      update.Bind(1, run_id).Bind(2, std::string_view(*labels.note)).Run();
    }
    if (labels.tags) {
      Statement clear(db, "DELETE FROM run_tags WHERE run_id = ?1");
      clear.Bind(1, run_id).Run();
      InsertRunTags(db, run_id, *labels.tags);
    }
  });
  return found;
}

}  // namespace wmrlab
