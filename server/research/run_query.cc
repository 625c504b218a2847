#include "server/research/run_query.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <memory>
#include <type_traits>
#include <variant>

#include "server/storage/run_metadata.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;
using Value = std::variant<std::int64_t, double, std::string>;

// Parameters bound by number, in the order the SQL text names them.
struct Binder {
  std::vector<Value> values;
  std::string Add(Value value) {
    values.push_back(std::move(value));
    // Appended, not "?" + to_string(...): GCC 12's -Wrestrict misfires on operator+(const char*, string&&).
    std::string name = "?";
    name += std::to_string(values.size());
    return name;
  }
  void BindTo(Statement& statement) const {
    for (std::size_t i = 0; i < values.size(); ++i) {
      const int index = static_cast<int>(i + 1);
      std::visit([&](const auto& v) {
        if constexpr (std::is_same_v<std::decay_t<decltype(v)>, std::string>) statement.Bind(index, std::string_view(v));
        else statement.Bind(index, v);
      }, values[i]);
    }
  }
};

bool IsWordChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == ':' || c == '/' || c == '+' ||
         c == '-';
}
bool IsKeyChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; }
bool AllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::optional<double> ParseNumber(const std::string& text) {
  double value = 0;
  const char* end = text.data() + text.size();
  const char* begin = text.data() + (!text.empty() && text[0] == '+' ? 1 : 0);
  auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) return std::nullopt;
  return value;
}

// $."a"."b"[0] from the keys; keys of [A-Za-z0-9_-] only (what the scenario and metrics use),
// so that nothing in a path needs quoting beyond the quotes.
std::string JsonPath(const std::vector<std::string>& keys) {
  std::string path = "$";
  for (const auto& key : keys) path += AllDigits(key) ? "[" + key + "]" : ".\"" + key + "\"";
  return path;
}

// Splits a dotted path (after "params." / "metrics.") into keys; nullopt when a key is empty or
// has a character outside [A-Za-z0-9_-].
std::optional<std::vector<std::string>> DottedKeys(const std::string& text) {
  std::vector<std::string> keys;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = text.find('.', start);
    std::string key = text.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (key.empty() || !std::all_of(key.begin(), key.end(), IsKeyChar)) return std::nullopt;
    keys.push_back(std::move(key));
    if (dot == std::string::npos) return keys;
    start = dot + 1;
  }
}

const char* kFieldList = "id, name, preset, controller, status, note, tag, created, params.<path>, metrics.<path>";

// The runs table's column of a plain field, or "" when it is not one.
std::string PlainColumn(const std::string& field) {
  static const std::vector<std::pair<std::string, std::string>> columns = {
      {"id", "runs.id"},         {"name", "runs.name"},     {"preset", "runs.preset"},
      {"controller", "runs.controller"}, {"status", "runs.status"}, {"note", "runs.note"},
      {"created", "runs.created_at"}};
  for (const auto& [name, column] : columns)
    if (name == field) return column;
  return "";
}

std::optional<RunColumn> ColumnOf(const std::string& text) {
  RunColumn column;
  if (!text.empty() && text[0] == '/') {  // a JSON pointer into the metrics
    std::vector<std::string> keys;
    std::size_t start = 1;
    while (true) {
      const std::size_t slash = text.find('/', start);
      std::string key = text.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
      if (key.empty() || !std::all_of(key.begin(), key.end(), IsKeyChar)) return std::nullopt;
      keys.push_back(std::move(key));
      if (slash == std::string::npos) break;
      start = slash + 1;
    }
    column.kind = RunColumn::Kind::kMetric;
    column.json_path = JsonPath(keys);
    return column;
  }
  for (const auto& [prefix, kind] : {std::pair{std::string("params."), RunColumn::Kind::kScenario},
                                     std::pair{std::string("metrics."), RunColumn::Kind::kMetric}}) {
    if (text.rfind(prefix, 0) != 0) continue;
    auto keys = DottedKeys(text.substr(prefix.size()));
    if (!keys) return std::nullopt;
    column.kind = kind;
    column.json_path = JsonPath(*keys);
    return column;
  }
  column.sql_column = PlainColumn(text);
  if (column.sql_column.empty()) return std::nullopt;
  return column;
}

std::string JsonDocument(const RunColumn& column) {
  return column.kind == RunColumn::Kind::kScenario ? "runs.scenario" : "m.data";
}

// Unix ms of an ISO date (UTC): YYYY-MM-DD, optionally THH:MM, :SS, .fff and a trailing Z.
std::optional<std::int64_t> ParseIsoDate(const std::string& text) {
  int year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0, millis = 0;
  auto digits = [&](std::size_t at, std::size_t count, int& out) {
    if (at + count > text.size()) return false;
    out = 0;
    for (std::size_t i = at; i < at + count; ++i) {
      if (text[i] < '0' || text[i] > '9') return false;
      out = out * 10 + (text[i] - '0');
    }
    return true;
  };
  if (!digits(0, 4, year) || text.size() < 10 || text[4] != '-' || !digits(5, 2, month) || text[7] != '-' ||
      !digits(8, 2, day))
    return std::nullopt;
  std::size_t at = 10;
  if (at < text.size() && (text[at] == 'T' || text[at] == ' ')) {
    if (!digits(at + 1, 2, hour) || at + 3 >= text.size() || text[at + 3] != ':' || !digits(at + 4, 2, minute))
      return std::nullopt;
    at += 6;
    if (at < text.size() && text[at] == ':') {
      if (!digits(at + 1, 2, second)) return std::nullopt;
      at += 3;
      if (at < text.size() && text[at] == '.') {
        if (!digits(at + 1, 3, millis)) return std::nullopt;
        at += 4;
      }
    }
  }
  if (at < text.size() && text[at] == 'Z') ++at;
  if (at != text.size() || month < 1 || month > 12 || day < 1 || day > 31 || hour > 23 || minute > 59 || second > 60)
    return std::nullopt;
  // Days from 1970-01-01 (H. Hinnant's days_from_civil).
  const int y = year - (month <= 2 ? 1 : 0);
  const int era = (y >= 0 ? y : y - 399) / 400;
  const int yoe = y - era * 400;
  const int doy = (153 * (month + (month > 2 ? -3 : 9)) + 2) / 5 + day - 1;
  const int doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  const std::int64_t days = std::int64_t{era} * 146097 + doe - 719468;
  return ((days * 24 + hour) * 60 + minute) * 60000 + std::int64_t{second} * 1000 + millis;
}

// --- the parser: text -> SQL (with its parameters bound), in one pass ---------------------

struct Token {
  enum class Kind { kWord, kString, kOperator, kOpen, kClose, kEnd } kind = Kind::kEnd;
  std::string text;
  std::size_t position = 0;
};

class FilterCompiler {
 public:
  FilterCompiler(const std::string& text, Binder& binder) : text_(text), binder_(binder) {
    if (text_.size() > kMaxQueryChars)
      throw QueryError(kMaxQueryChars, "the query is " + std::to_string(text_.size()) + " characters long; at most " +
                                           std::to_string(kMaxQueryChars) + " are allowed");
    Advance();
  }

  std::string Compile() {
    std::string sql = Or(0);
    if (token_.kind != Token::Kind::kEnd) Expected("`and`, `or` or the end of the query");
    return sql;
  }

 private:
  [[noreturn]] void Expected(const std::string& what) const {
    const std::string got = token_.kind == Token::Kind::kEnd ? "the end of the query" : "\"" + token_.text + "\"";
    throw QueryError(token_.position, "at character " + std::to_string(token_.position + 1) + ": expected " + what +
                                          ", got " + got);
  }

  void Advance() {
    std::size_t at = position_;
    while (at < text_.size() && std::isspace(static_cast<unsigned char>(text_[at]))) ++at;
    token_ = Token{};
    token_.position = at;
    if (at >= text_.size()) {
      position_ = at;
      return;
    }
    const char c = text_[at];
    if (c == '(' || c == ')') {
      token_.kind = c == '(' ? Token::Kind::kOpen : Token::Kind::kClose;
      token_.text = std::string(1, c);
      position_ = at + 1;
      return;
    }
    if (c == '"' || c == '\'') {
      std::string value;
      std::size_t i = at + 1;
      for (; i < text_.size() && text_[i] != c; ++i) {
        if (text_[i] == '\\' && i + 1 < text_.size()) ++i;  // \" or \\ inside
        value += text_[i];
      }
      if (i >= text_.size()) throw QueryError(at, "at character " + std::to_string(at + 1) + ": the string is not closed (expected " + std::string(1, c) + ")");
      token_.kind = Token::Kind::kString;
      token_.text = std::move(value);
      position_ = i + 1;
      return;
    }
    for (const char* op : {"!=", "<=", ">=", "=", "<", ">", "~"}) {
      const std::string_view view(op);
      if (text_.compare(at, view.size(), view) == 0) {
        token_.kind = Token::Kind::kOperator;
        token_.text = std::string(view);
        position_ = at + view.size();
        return;
      }
    }
    std::size_t end = at;
    while (end < text_.size() && IsWordChar(text_[end])) ++end;
    if (end == at) {
      token_.kind = Token::Kind::kWord;  // reported by the caller as unexpected
      token_.text = std::string(1, c);
      throw QueryError(at, "at character " + std::to_string(at + 1) + ": unexpected character \"" + token_.text +
                               "\" (a field, an operator = != < <= > >= ~, a value, and, or, parentheses)");
    }
    token_.kind = Token::Kind::kWord;
    token_.text = text_.substr(at, end - at);
    position_ = end;
  }

  bool IsKeyword(const char* word) const {
    if (token_.kind != Token::Kind::kWord) return false;
    std::string lower = token_.text;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    return lower == word;
  }

  std::string Or(int depth) {
    std::string sql = And(depth);
    while (IsKeyword("or")) {
      Advance();
      sql = sql + " OR " + And(depth);
    }
    return sql;
  }

  std::string And(int depth) {
    std::string sql = Primary(depth);
    while (IsKeyword("and")) {
      Advance();
      sql = sql + " AND " + Primary(depth);
    }
    return sql;
  }

  std::string Primary(int depth) {
    if (token_.kind == Token::Kind::kOpen) {
      if (depth + 1 > kMaxQueryDepth)
        throw QueryError(token_.position, "at character " + std::to_string(token_.position + 1) +
                                              ": parentheses nest deeper than " + std::to_string(kMaxQueryDepth));
      Advance();
      std::string inner = Or(depth + 1);
      if (token_.kind != Token::Kind::kClose) Expected("\")\", `and` or `or`");
      Advance();
      return "(" + inner + ")";
    }
    return Comparison();
  }

  std::string Comparison() {
    if (token_.kind != Token::Kind::kWord || IsKeyword("and") || IsKeyword("or"))
      Expected(std::string("a field (") + kFieldList + ") or \"(\"");
    if (++comparisons_ > kMaxQueryComparisons)
      throw QueryError(token_.position, "at character " + std::to_string(token_.position + 1) + ": more than " +
                                            std::to_string(kMaxQueryComparisons) + " comparisons");
    const Token field = token_;
    std::optional<RunColumn> column;
    if (field.text != "tag") {
      column = ColumnOf(field.text);
      if (!column) Expected(std::string("a field (") + kFieldList + ")");
    }
    Advance();
    if (token_.kind != Token::Kind::kOperator) Expected("an operator (= != < <= > >= ~)");
    const Token op = token_;
    Advance();
    if (token_.kind != Token::Kind::kWord && token_.kind != Token::Kind::kString)
      Expected("a value (a number, a \"quoted string\" or a word)");
    const Token value = token_;
    Advance();
    // A plain double and a flag, not an optional: GCC 12 at -O3 takes the optional's value for
    // possibly uninitialised (-Wmaybe-uninitialized).
    double number_value = 0;
    bool has_number = false;
    if (value.kind != Token::Kind::kString)
      if (const auto parsed = ParseNumber(value.text)) {
        number_value = *parsed;
        has_number = true;
      }

    auto refuse_op = [&](const std::string& rule) {
      throw QueryError(op.position, "at character " + std::to_string(op.position + 1) + ": " + field.text +
                                        " takes " + rule + ", got \"" + op.text + "\"");
    };
    if (field.text == "tag") {
      if (op.text == "=" || op.text == "!=")
        return std::string(op.text == "=" ? "" : "NOT ") + "runs.id IN (SELECT run_id FROM run_tags WHERE tag = " +
               binder_.Add(value.text) + ")";
      if (op.text == "~")
        return "runs.id IN (SELECT run_id FROM run_tags WHERE tag LIKE " + binder_.Add(ContainsPattern(value.text)) +
               " ESCAPE '\\')";
      refuse_op("=, != or ~");
    }
    const std::string sql_op = op.text;
    if (column->kind == RunColumn::Kind::kColumn) {
      const std::string& col = column->sql_column;
      if (field.text == "created" || field.text == "id") {
        if (op.text == "~") refuse_op("= != < <= > >=");
        std::optional<std::int64_t> at;
        if (has_number && std::abs(number_value) < 9e15) at = static_cast<std::int64_t>(number_value);
        else if (field.text == "created") at = ParseIsoDate(value.text);
        if (!at)
          throw QueryError(value.position, "at character " + std::to_string(value.position + 1) + ": " + field.text +
                                               (field.text == "created"
                                                    ? " takes Unix ms or an ISO date (2026-12-18, 2026-12-18T10:30:00Z)"
                                                    : " takes an integer") +
                                               ", got \"" + value.text + "\"");
        return col + " " + sql_op + " " + binder_.Add(*at);
      }
      if (op.text == "~") return col + " LIKE " + binder_.Add(ContainsPattern(value.text)) + " ESCAPE '\\'";
      if (op.text == "!=") return col + " IS NOT " + binder_.Add(value.text);
      return col + " " + sql_op + " " + binder_.Add(value.text);
    }
    // A JSON value of the scenario or the metrics.
    const std::string document = JsonDocument(*column);
    const std::string path = binder_.Add(column->json_path);
    const std::string extract = "json_extract(" + document + ", " + path + ")";
    if (op.text == "~") return "CAST(" + extract + " AS TEXT) LIKE " + binder_.Add(ContainsPattern(value.text)) + " ESCAPE '\\'";
    if (has_number) {
      const std::string guard = "json_type(" + document + ", " + path + ") IN ('integer', 'real')";
      const std::string bound = binder_.Add(number_value);
      if (op.text == "!=") return "NOT coalesce(" + guard + " AND " + extract + " = " + bound + ", 0)";
      return "(" + guard + " AND " + extract + " " + sql_op + " " + bound + ")";
    }
    if (op.text == "!=") return extract + " IS NOT " + binder_.Add(value.text);
    return extract + " " + sql_op + " " + binder_.Add(value.text);
  }

  const std::string& text_;
  Binder& binder_;
  std::size_t position_ = 0;
  Token token_;
  int comparisons_ = 0;
};

// The WHERE clause of the request (" WHERE 1 AND ..."), its parameters added to `binder`.
std::string WhereClause(const RunListRequest& request, Binder& binder) {
  std::string where = " WHERE 1";
  if (!request.statuses.empty()) {
    where += " AND runs.status IN (";
    for (std::size_t i = 0; i < request.statuses.size(); ++i) where += (i ? ", " : "") + binder.Add(request.statuses[i]);
    where += ")";
  }
  if (request.controller) where += " AND runs.controller = " + binder.Add(*request.controller);
  if (request.preset) where += " AND runs.preset = " + binder.Add(*request.preset);
  if (request.name_contains)
    where += " AND runs.name LIKE " + binder.Add(ContainsPattern(*request.name_contains)) + " ESCAPE '\\'";
  const bool blank = std::all_of(request.filter.begin(), request.filter.end(),
                                 [](unsigned char c) { return std::isspace(c) != 0; });
  // A blank query is no filter, but only within the bound (the compiler refuses a longer one).
  if (!blank || request.filter.size() > kMaxQueryChars)
    where += " AND (" + FilterCompiler(request.filter, binder).Compile() + ")";
  return where;
}

constexpr const char* kFrom = " FROM runs LEFT JOIN metrics AS m ON m.run_id = runs.id";

json ReadJsonValue(const Statement& row, int type_column) {
  if (row.IsNull(type_column)) return nullptr;
  const std::string type = row.Text(type_column);
  const int value = type_column + 1;
  if (type == "integer") return row.Integer(value);
  if (type == "real") return row.Real(value);
  if (type == "text") return row.Text(value);
  if (type == "true") return true;
  if (type == "false") return false;
  if (type == "null") return nullptr;
  return json::parse(row.Text(value), nullptr, false);  // an object or array: its JSON text
}

}  // namespace

RunColumn ParseRunColumn(const std::string& text) {
  auto column = ColumnOf(text);
  if (!column) throw QueryError(0, std::string("expected a field (") + kFieldList + ") or a metric pointer (/errors/position_error/rms), got \"" + text + "\"");
  return *column;
}

void CheckRunFilter(const std::string& filter) {
  Binder binder;
  FilterCompiler(filter, binder).Compile();
}

RunListPage ListRunsByQuery(Store& store, const RunListRequest& request) {
  if (request.metrics.size() > kMaxQueryMetrics)
    throw std::invalid_argument("metrics: at most " + std::to_string(kMaxQueryMetrics) + " metrics, got " +
                                std::to_string(request.metrics.size()));
  std::vector<RunColumn> metric_columns;
  for (const auto& name : request.metrics) {
    auto column = ColumnOf(name);
    // A bare dotted path (errors.position_error.rms) names a metric too.
    if (!column || column->kind == RunColumn::Kind::kColumn) column = ColumnOf("metrics." + name);
    if (!column) throw std::invalid_argument("metrics: " + name + " is not a metric pointer (/errors/position_error/rms)");
    metric_columns.push_back(*column);
  }
  std::optional<RunColumn> sort;
  if (request.sort) {
    sort = ColumnOf(*request.sort);
    if (!sort) throw std::invalid_argument("sort");
  }

  Binder count_binder;
  const std::string count_sql = std::string("SELECT COUNT(*)") + kFrom + WhereClause(request, count_binder);

  Binder binder;
  std::string select = "SELECT " + std::string(RunSummaryColumns()) +
                       ", runs.note, (SELECT group_concat(tag, ' ') FROM run_tags WHERE run_tags.run_id = runs.id)";
  for (const RunColumn& column : metric_columns) {
    const std::string document = JsonDocument(column);
    const std::string path = binder.Add(column.json_path);
    select += ", json_type(" + document + ", " + path + "), json_extract(" + document + ", " + path + ")";
  }
  std::string sql = select + kFrom + WhereClause(request, binder);
  const std::string direction = request.ascending ? " ASC" : " DESC";
  if (!sort) {
    sql += " ORDER BY runs.id" + direction;
  } else if (sort->kind == RunColumn::Kind::kColumn) {
    sql += " ORDER BY " + sort->sql_column + " IS NULL, " + sort->sql_column + direction + ", runs.id DESC";
  } else {
    // Numbers first (in the order asked), then text values ("NaN"), then runs without it.
    const std::string document = JsonDocument(*sort);
    const std::string path = binder.Add(sort->json_path);
    sql += " ORDER BY coalesce(json_type(" + document + ", " + path + ") IN ('integer', 'real'), -1) DESC, json_extract(" +
           document + ", " + path + ")" + direction + ", runs.id DESC";
  }
  sql += " LIMIT " + binder.Add(static_cast<std::int64_t>(std::max(request.limit, 0))) + " OFFSET " +
         binder.Add(static_cast<std::int64_t>(std::max(request.offset, 0)));

  RunListPage page;
  store.Read([&](Database& db) {
    Statement count(db, count_sql);
    count_binder.BindTo(count);
    count.Step();
    page.total = count.Integer(0);
    Statement rows(db, sql);
    binder.BindTo(rows);
    while (rows.Step()) {
      RunListRow row;
      row.run = ReadRunSummary(rows);
      row.run.note = rows.Text(15);
      if (auto tags = rows.OptionalText(16)) {
        std::size_t start = 0;
        while (start < tags->size()) {
          const std::size_t space = tags->find(' ', start);
          const std::size_t end = space == std::string::npos ? tags->size() : space;
          if (end > start) row.run.tags.push_back(tags->substr(start, end - start));
          start = end + 1;
        }
        std::sort(row.run.tags.begin(), row.run.tags.end());
      }
      row.metric_values = json::object();
      for (std::size_t i = 0; i < metric_columns.size(); ++i)
        row.metric_values[request.metrics[i]] = ReadJsonValue(rows, 17 + static_cast<int>(2 * i));
      page.rows.push_back(std::move(row));
    }
  });
  return page;
}

}  // namespace wmrlab
