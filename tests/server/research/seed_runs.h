#pragma once
// Seeds a store with `count` ended runs directly (one transaction of plain INSERTs, no
// simulation): for the run query's test and bench/bench_run_query. Run i (1-based id i + 1):
//   controller  rmpc, kanayama, cascade, fuzzy_slip in turn (i % 4)
//   preset      "kanayama-circle" for even i, none for odd i
//   name        "run <i>"; created_at 1,765,000,000,000 + i s (Unix ms)
//   scenario    {"controller": {"type", "params": {"k1": (i % 10) * 0.5}}, "duration": 10}
//   metrics     errors.position_error.rms = (i % 1000) / 10000 ("NaN" when i % 97 == 0),
//               e_max = twice that, and 40 more leaves so a metrics document weighs what a
//               real one does (about 1.5 kB)
//   tags        "thesis" when i % 10 == 0, "batch:7" when i % 50 == 0

#include <string>

#include <nlohmann/json.hpp>

#include "server/storage/store.h"

namespace wmrlab::testing {

inline constexpr std::int64_t kSeedCreatedMs = 1765000000000;

inline void SeedRuns(Store& store, int count) {
  static const char* kControllers[] = {"rmpc", "kanayama", "cascade", "fuzzy_slip"};
  store.Write([&](Database& db) {
    Statement run(db, R"sql(
      INSERT INTO runs (name, preset, controller, scenario, status, created_at, code_version, note)
      VALUES (?1, ?2, ?3, ?4, 'finished', ?5, 'seed', ?6))sql");
    Statement metrics(db, "INSERT INTO metrics (run_id, data) VALUES (?1, ?2)");
    Statement tag(db, "INSERT INTO run_tags (run_id, tag) VALUES (?1, ?2)");
    for (int i = 0; i < count; ++i) {
      const std::string controller = kControllers[i % 4];
      nlohmann::json scenario = {{"controller", {{"type", controller}, {"params", {{"k1", (i % 10) * 0.5}}}}},
                                 {"duration", 10}};
      const double rms = (i % 1000) / 10000.0;
      nlohmann::json errors = {{"position_error", {{"rms", i % 97 == 0 ? nlohmann::json("NaN") : nlohmann::json(rms)},
                                                   {"e_max", 2 * rms}}}};
      nlohmann::json effort = nlohmann::json::object();
      for (int k = 0; k < 40; ++k) effort["leaf_" + std::to_string(k)] = k * 0.125 + i;
      const nlohmann::json metric_doc = {{"errors", errors}, {"effort", effort}};
      run.Reset();
      run.Bind(1, std::string_view("run " + std::to_string(i)));
      if (i % 2 == 0) run.Bind(2, std::string_view("kanayama-circle"));
      else run.BindNull(2);
      run.Bind(3, std::string_view(controller))
          .Bind(4, std::string_view(scenario.dump()))
          .Bind(5, kSeedCreatedMs + std::int64_t{i} * 1000)
          .Bind(6, std::string_view(i % 3 == 0 ? "a note" : ""))
          .Run();
      const std::int64_t id = db.LastInsertRowId();
      metrics.Reset();
      metrics.Bind(1, id).Bind(2, std::string_view(metric_doc.dump())).Run();
      auto add_tag = [&](const char* name) {
        tag.Reset();
        tag.Bind(1, id).Bind(2, std::string_view(name)).Run();
      };
      if (i % 10 == 0) add_tag("thesis");
      if (i % 50 == 0) add_tag("batch:7");
    }
  });
}

}  // namespace wmrlab::testing
