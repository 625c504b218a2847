#pragma once
// `open-loop` — plays a table of plant inputs with a zero-order hold, ignoring the observation:
//   u(t) = row_k[1..]  for t_k ≤ t < t_{k+1},   u(t) = last row for t ≥ t_last,
//   u(t) = 0           for t < t_0 (when the first row starts after 0).
// The loop calls it every integration step (period 0), so a switch at t_k takes effect at the
// first step with t ≥ t_k (within 1e-9·(1 + |t|) s, so a t_k that is a multiple of dt switches
// exactly at that step despite rounding of k·dt).
//
// Inputs: none besides the time of the observation. Output: the row's inputs, the plant's
// units (e.g. [v, ω] for the unicycle, [τ_right, τ_left] or voltages for the diffdrive).
// Parameters:
//   commands  table [[t, u0, u1, ...], ...], t in s: at least one row, t strictly increasing,
//             every row the plant's input count + 1 wide (checked at construction)
// Diagnostics: row — the index of the row in force (−1 before the first).

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/controller_catalog.h"
#include "controllers/schema_tuned_controller.h"

namespace wmrlab {

class OpenLoopController final : public SchemaTunedController {
 public:
  // Throws ValidationError (pointers under /controller/params) when a row's width does not
  // match the plant's inputs.
  OpenLoopController(const nlohmann::json& params, const ControllerContext& context);

  static const ParameterSchema& Schema();
  // Schema plus the table's shape rules (non-empty, uniform width ≥ 2, increasing times).
  static nlohmann::json Resolve(const nlohmann::json& params, const std::string& pointer, ValidationIssues& issues);

  std::string type() const override { return "open-loop"; }
  double period() const override { return 0.0; }
  int command_size() const override { return inputs_; }
  std::vector<ChannelSpec> diagnostic_channels() const override {
    return {{"row", "1", "index of the commands row in force (−1 before the first)"}};
  }

  void Reset(const Observation& first, const ReferencePoint& reference) override;
  void Compute(const ControllerInput& in, ControllerOutput& out) override;

 private:
  void ReadTunables() override {}  // nothing is tunable: the schema refuses every change
  int inputs_ = 0;
  std::vector<double> times_;               // t_k
  std::vector<Eigen::VectorXd> commands_;   // row_k[1..]
};

// `open-loop` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry OpenLoopEntry();

}  // namespace wmrlab
