#pragma once
// The "true disturbance" a disturbance-estimating controller records next to its estimate, so a
// chart can plot both (two-time-scale, backstepping-observer). The controller is given a copy of
// the scenario's disturbance spec as its `true_disturbance` parameter and evaluates it at the
// observation time for the diagnostic channels only: the law never reads it. (A controller sees
// neither the scenario's disturbances nor the plant's state, by design; passing the spec in keeps
// that wall and keeps the truth computed by the same code that disturbs the plant.)

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/catalog.h"
#include "sim/channel_spec.h"
#include "sim/parameters.h"

namespace wmrlab {

class DisturbanceTruth {
 public:
  // The parameter declaration: an object, {} (the default) for none.
  static ParameterSpec Spec() {
    return Object("true_disturbance",
                  "optional disturbance spec {\"type\", \"params\"} recorded as tau_d_true_right/left next to the "
                  "estimate (diagnostics only; give the scenario's own)",
                  nlohmann::json::object());
  }
  // Resolves a non-empty spec with the disturbance catalog (issues under pointer/true_disturbance).
  static void Resolve(nlohmann::json& resolved, const std::string& pointer, ValidationIssues& issues) {
    if (!resolved.contains("true_disturbance") || resolved["true_disturbance"].empty()) return;
    nlohmann::json spec = Disturbances().ResolveSpec(resolved["true_disturbance"], pointer + "/true_disturbance", issues);
    if (!spec.is_null()) resolved["true_disturbance"] = std::move(spec);
  }

  DisturbanceTruth() = default;
  // `spec` as Resolve left it; `seed` the run's (for a gaussian truth).
  DisturbanceTruth(const nlohmann::json& spec, std::uint64_t seed) {
    if (spec.empty()) return;
    if (const auto* entry = Disturbances().Find(spec.at("type").get<std::string>()))
      disturbance_ = entry->make(spec.at("params"), seed, 0);
  }

  bool present() const { return disturbance_ != nullptr; }
  // τ_d [right, left] at time t. No allocation.
  Eigen::Vector2d TorqueAt(double t) {
    value_.Clear();
    disturbance_->AddTo(t, value_);
    return value_.torque;
  }

  // The diagnostics it records, last in the controller's list: tau_d_true_right, tau_d_true_left
  // when present, none otherwise.
  void AppendChannels(std::vector<ChannelSpec>& channels) const {
    if (present())
      channels.insert(channels.end(), {{"tau_d_true_right", "N·m", "the scenario's true wheel-torque disturbance"},
                                       {"tau_d_true_left", "N·m", "the scenario's true wheel-torque disturbance"}});
  }
  // Writes τ_d at time t to out[k], out[k + 1] when present (the slots AppendChannels named).
  void Write(double t, Eigen::VectorXd& out, Eigen::Index k) {
    if (!present()) return;
    const Eigen::Vector2d truth = TorqueAt(t);
    out[k] = truth[0];
    out[k + 1] = truth[1];
  }

 private:
  std::unique_ptr<Disturbance> disturbance_;
  PlantDisturbance value_;
};

}  // namespace wmrlab
