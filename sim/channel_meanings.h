#pragma once
// The meanings of enumerated channels, beside their ChannelSpec (sim/channel_spec.h): the codes
// of the simulation's solver channels (sim/simulator.cc's table: solver_status, solver_failed,
// and controllers' per-robot copies solver_status_r0, ...), so that a chart can print what a
// code means and flag the codes that are a problem, and what a run says of its channels to
// clients (GET /api/runs/{id} and the viewer's hello: "channel_meta").

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "sim/channel_spec.h"

namespace wmrlab {

// One code of an enumerated channel: 5 -> "hit max evaluations", flagged (worth a look).
struct ChannelValueMeaning {
  double value = 0;
  std::string meaning;
  bool flagged = false;  // a failure or a stop short of convergence
};

struct EnumeratedChannel {
  ChannelSpec spec;  // name, unit "1", what the codes are
  std::vector<ChannelValueMeaning> values;
};

// The spec and codes of `name` when it is one of the solver's enumerated channels, else one
// with an empty name. `solver` is the controller's "solver" parameter ("nlopt" or
// "gauss-newton-rti"), whose codes solver_status carries.
EnumeratedChannel SolverChannel(std::string_view name, std::string_view solver);

// {name: {"unit", and where known "description", "values": {"5": "hit max evaluations"},
// "flagged": ["5", ...]}} from a run's channel names and units and its scenario (whose
// controller's "solver" parameter, at any depth, picks the solver codes).
nlohmann::json ChannelMetaJson(const std::vector<std::string>& names, const std::vector<std::string>& units,
                               const nlohmann::json& scenario);

}  // namespace wmrlab
