// The codes of the solver channels, as SolverReport::status carries them (sim/controller.h):
// NLopt's nlopt_result for the NLopt solvers, GaussNewtonStatus (controllers/numerics) for
// gauss-newton-rti; they agree with the description controllers give of them
// (controllers/rmpc_controller.cc's SolverStatusCodes).

#include "sim/channel_meanings.h"

#include <cmath>

#include <nlohmann/json.hpp>

namespace wmrlab {
namespace {

std::vector<ChannelValueMeaning> NloptCodes() {
  return {{1, "success", false},
          {2, "reached stopval", false},
          {3, "converged (ftol)", false},
          {4, "converged (xtol)", false},
          {5, "hit max evaluations", true},
          {6, "hit max time", true},
          {-1, "failure", true},
          {-2, "invalid arguments", true},
          {-3, "out of memory", true},
          {-4, "roundoff limited", true},
          {-5, "forced stop", true}};
}

std::vector<ChannelValueMeaning> GaussNewtonCodes() {
  return {{1, "converged", false},
          {2, "step budget used", false},
          {-1, "QP infeasible", true},
          {-2, "QP not convex", true},
          {-3, "QP iteration limit", true}};
}

// "solver_status_r3" -> "solver_status"; other names unchanged.
std::string_view WithoutRobotSuffix(std::string_view name) {
  const auto at = name.rfind("_r");
  if (at == std::string_view::npos || at + 2 >= name.size()) return name;
  for (std::size_t i = at + 2; i < name.size(); ++i)
    if (name[i] < '0' || name[i] > '9') return name;
  return name.substr(0, at);
}

// The first string "solver" parameter under the scenario's controller (a cascade nests its
// inner and outer controllers), "" when none.
std::string SolverOf(const nlohmann::json& node, int depth = 0) {
  if (depth > 8 || !node.is_object()) return "";
  if (auto it = node.find("solver"); it != node.end() && it->is_string()) return it->get<std::string>();
  for (const auto& [key, value] : node.items()) {
    const std::string found = SolverOf(value, depth + 1);
    if (!found.empty()) return found;
  }
  return "";
}

std::string CodeKey(double value) {
  return std::to_string(static_cast<long long>(std::llround(value)));
}

}  // namespace

nlohmann::json ChannelMetaJson(const std::vector<std::string>& names, const std::vector<std::string>& units,
                               const nlohmann::json& scenario) {
  const std::string solver =
      scenario.is_object() && scenario.contains("controller") ? SolverOf(scenario["controller"]) : "";
  nlohmann::json meta = nlohmann::json::object();
  for (std::size_t i = 0; i < names.size(); ++i) {
    nlohmann::json entry = {{"unit", i < units.size() ? units[i] : ""}};
    const EnumeratedChannel channel = SolverChannel(names[i], solver);
    if (!channel.spec.name.empty()) {
      entry["description"] = channel.spec.description;
      nlohmann::json values = nlohmann::json::object();
      nlohmann::json flagged = nlohmann::json::array();
      for (const ChannelValueMeaning& code : channel.values) {
        values[CodeKey(code.value)] = code.meaning;
        if (code.flagged) flagged.push_back(CodeKey(code.value));
      }
      entry["values"] = std::move(values);
      entry["flagged"] = std::move(flagged);
    }
    meta[names[i]] = std::move(entry);
  }
  return meta;
}

EnumeratedChannel SolverChannel(std::string_view name, std::string_view solver) {
  const std::string_view base = WithoutRobotSuffix(name);
  if (base == "solver_status") {
    const bool gauss_newton = solver == "gauss-newton-rti";
    return {{std::string(name), "1",
             gauss_newton ? "solver status: GaussNewtonStatus of the gauss-newton-rti solver"
                          : "solver status: NLopt's nlopt_result"},
            gauss_newton ? GaussNewtonCodes() : NloptCodes()};
  }
  if (base == "solver_failed")
    return {{std::string(name), "1", "1 when the solve failed (the run keeps the last plan or a fallback)"},
            {{0, "ok", false}, {1, "failed", true}}};
  return {};
}

}  // namespace wmrlab
