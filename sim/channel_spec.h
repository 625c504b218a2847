#pragma once
// One recorded channel as its owner declares it: the name, the SI unit and, where the name and
// unit do not say it all, what the value means. Plants declare their channels with it
// (sim/plant.h's DeclaredPlant), controllers their diagnostics (sim/controller.h), and the
// simulation lays out its samples from these declarations (sim/simulator.h), so a name and its
// unit are written in one place and cannot drift apart.
//
// Unit spelling, as the channel table uses it: "m", "rad", "s", "m/s", "rad/s", "m/s²",
// "rad/s²", "N", "N·m", "V", "kg", "kg·m²", "µs", "1" for a dimensionless value, a flag or an
// enumerated code (the description then names the codes, and `values` lists them one by one so
// a chart can print the meaning of a code and flag the ones that are a problem).

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace wmrlab {

// One code of an enumerated channel: 5 -> "hit max evaluations", flagged (worth a look).
struct ChannelValueMeaning {
  double value = 0;
  std::string meaning;
  bool flagged = false;  // a failure or a stop short of convergence
};

struct ChannelSpec {
  std::string name;
  std::string unit;
  std::string description = {};
  std::vector<ChannelValueMeaning> values = {};  // enumerated channels only
};

// The meanings of the simulation's own enumerated solver channels (sim/simulator.cc's table:
// solver_status, solver_failed) and of controllers' per-robot copies of them (solver_status_r0,
// ...): the spec with unit, description and values for `name` when it is one of them, else a
// spec with an empty name. `solver` is the controller's "solver" parameter ("nlopt" or "gauss-newton-rti"),
// whose codes solver_status carries.
ChannelSpec SolverChannelSpec(std::string_view name, std::string_view solver);

// What a run says of its channels, for clients (GET /api/runs/{id} and the viewer's hello:
// "channel_meta"): {name: {"unit", and where known "description", "values": {"5": "hit max
// evaluations"}, "flagged": ["5", ...]}} from the run's channel names and units and its scenario
// (whose controller's "solver" parameter, at any depth, picks the solver codes).
nlohmann::json ChannelMetaJson(const std::vector<std::string>& names, const std::vector<std::string>& units,
                               const nlohmann::json& scenario);

}  // namespace wmrlab
