#pragma once
// A batch document (POST /api/batches, `wmrlab batch`; docs/research-api.md) parsed and expanded
// into its members. Pure: no store, no presets, no simulation; every rule is checked here and
// every problem reported at once with its JSON Pointer.
//
//   grid    the cartesian product of each parameter's values (a range needs `steps`); the last
//           parameter varies fastest
//   random  `samples` points, each coordinate uniform in [min, max] (log-uniform with
//           scale "log"), from a generator seeded with `seed`
//   lhs     a Latin hypercube of `samples` points: each coordinate's range cut into `samples`
//           strata, one point per stratum, strata paired by independent random permutations
//   list    the explicit `points`: objects of JSON pointer -> value
// Then every point runs once per seed of `seeds` (Monte Carlo), which sets /seed.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/validation.h"

namespace wmrlab {

inline constexpr std::size_t kMaxBatchMembers = 10000;
// Pointers one member may set (parameters of a grid/random/lhs, keys of a list point).
inline constexpr std::size_t kMaxBatchParameters = 32;
// Values of all members together (members x pointers): what one request makes the server hold.
inline constexpr std::size_t kMaxBatchValues = 100000;

struct BatchParameter {
  std::string pointer;               // into the scenario, e.g. /controller/params/k1
  std::vector<nlohmann::json> values;  // explicit values (any JSON), or empty for a range
  double min = 0, max = 0;
  int steps = 0;                     // grid over a range: points including both ends
  bool log_scale = false;
  bool integer = false;              // round each value to an integer
};

struct BatchSpec {
  std::string name = "batch";
  nlohmann::json base;  // {"preset", "overrides"} or {"scenario"}; resolved by the caller
  std::string mode = "grid";
  std::vector<BatchParameter> parameters;
  int samples = 0;
  std::uint64_t seed = 1;
  std::vector<nlohmann::json> points;  // list mode
  std::vector<std::uint64_t> seeds;    // empty: the base scenario's seed
  int max_parallel = 0;                // 0: the server's worker count
};

struct BatchMember {
  nlohmann::json values = nlohmann::json::object();  // pointer -> value
  std::optional<std::uint64_t> seed;
  nlohmann::json ToJson() const;
  static BatchMember FromJson(const nlohmann::json& json);
};

// Parses the document; the issues name pointers into it (/parameters/0/min).
BatchSpec ParseBatchSpec(const nlohmann::json& document, ValidationIssues& issues);

// The members in order (the index is the member's index). The spec must have parsed cleanly.
std::vector<BatchMember> ExpandBatch(const BatchSpec& spec);

// Records an issue at the batch document's pointer (/parameters/0/pointer, /points/3/~1x) for
// every pointer of the spec that names no value of `base` (a canonical scenario).
void CheckPointersInBase(const BatchSpec& spec, const nlohmann::json& base, ValidationIssues& issues);

// `base` (a canonical scenario) with the member's values and seed set. Throws
// ValidationError naming /members/<index>/<pointer> when a pointer leads nowhere in the base.
nlohmann::json MemberScenario(const nlohmann::json& base, const BatchMember& member, std::size_t index);

// Deterministic uniform doubles in [0, 1) and integers below n (splitmix64): the same on every
// platform and standard library, unlike <random>'s distributions.
class PlanRandom {
 public:
  explicit PlanRandom(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next();
  double Uniform();
  std::uint64_t Below(std::uint64_t n);

 private:
  std::uint64_t state_;
};

}  // namespace wmrlab
