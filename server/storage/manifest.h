#pragma once
// A run's reproducibility manifest, stored with it at creation (docs/research-api.md):
//   {"scenario_hash": SHA-256 of the canonical scenario JSON, "seed", "code_version",
//    "solvers": {"eigen", "nlopt", "sqlite", "nlohmann_json", "boost", "compiler"},
//    "replayed_from": run id or null, "events_replayed": n}
// Two runs with equal scenario_hash, code_version and solver versions give equal samples (the
// simulator is deterministic); rerun (POST /api/runs/{id}/rerun) relies on that.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace wmrlab {

// Lower-case hex SHA-256 (FIPS 180-4) of `bytes`.
std::string Sha256Hex(std::string_view bytes);

// The versions of the libraries a run's numbers depend on, as compiled and linked.
nlohmann::json SolverVersions();

// `canonical_scenario` is ToJson(Scenario): its dump is the hashed text (nlohmann sorts keys,
// so the text is canonical).
nlohmann::json BuildManifest(const nlohmann::json& canonical_scenario, std::optional<std::int64_t> replayed_from,
                             std::size_t events_replayed);

}  // namespace wmrlab
