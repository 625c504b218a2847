#include "controllers/cascade_controller.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "controllers/rmpc_controller.h"
#include "sim/unicycle_plant.h"

namespace wmrlab {

namespace {

constexpr const char* kRoles[] = {"outer", "inner"};
// A tube ratio above 1 by more than this is outside U_tube (rmpc's constraint_tolerance default:
// an active tube constraint sits at 1 up to rounding).
constexpr double kTubeTolerance = 1e-6;

// A part's construction problems carry pointers rooted at /controller (the part does not know it
// is nested); move them under /controller/params/<role>.
void AppendNested(const ValidationError& error, const std::string& role, ValidationIssues& issues) {
  const std::string root = "/controller/";
  for (const auto& issue : error.issues()) {
    std::string pointer = issue.pointer;
    if (pointer.rfind(root, 0) == 0) pointer = root + "params/" + role + "/" + pointer.substr(root.size());
    issues.AddRendered(pointer, issue.rule, issue.got);
  }
}

// Builds one part for `context.plant` after checking its declared needs against it. The outer
// is built for a unicycle view of the robot, so a need it misses means "this is not a kinematic
// law".
std::unique_ptr<Controller> BuildPart(const std::string& role, const nlohmann::json& spec,
                                      const ControllerContext& context, ValidationIssues& issues) {
  const std::string type = spec.at("type").get<std::string>();
  const std::string pointer = "/controller/params/" + role + "/type";
  const auto* entry = Controllers().Find(type);
  if (!entry) {
    issues.Add(pointer, "must be one of: " + Controllers().Names(), &spec.at("type"));
    return nullptr;
  }
  const ValidationIssues unmet = CheckControllerFits(*entry, context.plant, pointer);
  if (!unmet.empty() && role == "outer") {
    for (const auto& issue : unmet.issues())
      issues.AddRendered(pointer,
                         "must be a kinematic controller commanding [v, ω] (a cascade's outer sees the robot as a "
                         "unicycle; it said: " + issue.rule + ")",
                         issue.got);
    return nullptr;
  }
  issues.Append(unmet);
  if (!unmet.empty()) return nullptr;
  try {
    return entry->make(spec.at("params"), context);
  } catch (const ValidationError& error) {
    AppendNested(error, role, issues);
    return nullptr;
  }
}

ControllerOutput SizedOutput(const Controller& controller) {
  ControllerOutput output;
  output.command = Eigen::VectorXd::Zero(controller.command_size());
  output.diagnostics = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(controller.diagnostic_channels().size()));
  return output;
}

}  // namespace

const ParameterSchema& CascadeController::Schema() {
  static const ParameterSchema schema{
      Object("outer", "the outer kinematic law {\"type\", \"params\"}, commanding [v_d, ω_d] (e.g. kanayama, rmpc)"),
      Object("inner", "the inner dynamic law {\"type\", \"params\"} tracking [v_d, ω_d] (e.g. computed-torque)"),
      AtLeast(Real("outer_period", 0.0, "s", "period of the outer law; 0 = the outer controller's own period"), 0.0),
      Choice("desired_rate", "difference", {"difference", "zero"},
             "ν̇_d for the inner loop: backward difference of the outer's outputs, or 0"),
  };
  return schema;
}

nlohmann::json CascadeController::Resolve(const nlohmann::json& params, const std::string& pointer,
                                          ValidationIssues& issues) {
  nlohmann::json resolved = Schema().Resolve(params, pointer, issues);
  for (const char* role : kRoles) {
    if (!resolved.contains(role)) continue;  // missing or not an object: already reported
    const nlohmann::json& spec = resolved[role];
    const std::string part = pointer + "/" + role;
    auto type = spec.find("type");
    if (type != spec.end() && type->is_string() && type->get<std::string>() == "cascade") {
      issues.Add(part + "/type", "must not be cascade (a cascade's outer and inner are plain controllers)", &*type);
      resolved.erase(role);
      continue;
    }
    resolved[role] = Controllers().ResolveSpec(spec, part, issues);
  }
  return resolved;
}

CascadeController::CascadeController(const nlohmann::json& params, const ControllerContext& context)
    : params_(params), rate_from_difference_(params.at("desired_rate").get<std::string>() == "difference") {
  ValidationIssues issues;
  UnicycleParams view;
  view.initial_pose = context.plant.Pose(context.plant.InitialState());
  kinematic_view_ = std::make_unique<UnicyclePlant>(
      view, nlohmann::json{{"initial_pose", {view.initial_pose.x(), view.initial_pose.y(), view.initial_pose.z()}},
                           {"max_speed", 0.0},
                           {"max_turn_rate", 0.0}});
  outer_ = BuildPart("outer", params.at("outer"), ControllerContext{*kinematic_view_, context.dt, context.seed}, issues);
  inner_ = BuildPart("inner", params.at("inner"), context, issues);
  if (outer_ && outer_->command_size() != 2) {
    issues.Add("/controller/params/outer/type",
               "must be a kinematic controller commanding [v, ω] (2 values); this one commands " +
                   std::to_string(outer_->command_size()),
               &params.at("outer").at("type"));
  }
  if (inner_ && inner_->command_size() != context.plant.input_size()) {
    issues.Add("/controller/params/inner/type",
               "must command the " + std::to_string(context.plant.input_size()) + " inputs of plant " +
                   context.plant.type() + "; this one commands " + std::to_string(inner_->command_size()),
               &params.at("inner").at("type"));
  }
  issues.ThrowIfAny();

  const double requested = params.at("outer_period").get<double>();
  outer_period_ = requested > 0 ? requested : outer_->period();
  outer_output_ = SizedOutput(*outer_);
  inner_output_ = SizedOutput(*inner_);
  desired_ = Eigen::VectorXd::Zero(2);
  desired_rate_ = Eigen::VectorXd::Zero(2);
  const PlantPorts ports = context.plant.ports();
  if (std::find(ports.measured.begin(), ports.measured.end(), kVelocitySignal) != ports.measured.end())
    tube_outer_ = dynamic_cast<const RmpcController*>(outer_.get());
  // The parts own their parameters; keep only the cascade's own here.
  params_.erase("outer");
  params_.erase("inner");
}

std::vector<ChannelSpec> CascadeController::diagnostic_channels() const {
  std::vector<ChannelSpec> channels = {{"v_d", "m/s", "the outer law's desired speed"},
                                       {"omega_d", "rad/s", "the outer law's desired turn rate"},
                                       {"v_d_rate", "m/s²", "time derivative of v_d"},
                                       {"omega_d_rate", "rad/s²", "time derivative of omega_d"}};
  const auto append = [&channels](const std::string& prefix, const Controller& part) {
    for (ChannelSpec channel : part.diagnostic_channels()) {
      channel.name = prefix + channel.name;
      channels.push_back(std::move(channel));
    }
  };
  append("outer.", *outer_);
  append("inner.", *inner_);
  if (tube_outer_) {
    channels.push_back({"command_tube_ratio", "1", "(|v_d|/a + |ω_d|/b) / λ_tube of the outer MPC's command (≤ 1: in U_tube)"});
    channels.push_back({"actual_velocity_tube_ratio", "1",
                        "(|v|/a + |ω|/b) / λ_tube of the robot's measured velocity (≤ 1: in U_tube)"});
    channels.push_back({"command_time_outside_tube", "s", "time so far with command_tube_ratio > 1"});
    channels.push_back({"actual_velocity_time_outside_tube", "s", "time so far with actual_velocity_tube_ratio > 1"});
  }
  return channels;
}

void CascadeController::Reset(const Observation& first, const ReferencePoint& reference) {
  outer_->Reset(first, reference);
  inner_->Reset(first, reference);
  desired_.setZero();
  desired_rate_.setZero();
  first_outer_time_ = first.t;
  outer_ticks_ = 0;
  last_outer_time_ = first.t;
  outer_ran_ = false;
  last_tick_time_ = first.t;
  command_outside_s_ = 0.0;
  actual_outside_s_ = 0.0;
}

void CascadeController::Compute(const ControllerInput& in, ControllerOutput& out) {
  const double t = in.observation.t;
  // Slack against the rounding of k·dt, so an outer period that is a multiple of dt is met exactly.
  const double slack = 1e-9 * (1.0 + std::fabs(t));
  const bool outer_due = !outer_ran_ || outer_period_ <= 0 ||
                         t + slack >= first_outer_time_ + static_cast<double>(outer_ticks_) * outer_period_;
  if (outer_due) {
    outer_output_.failed = false;
    outer_->Compute(ControllerInput{in.observation, in.reference}, outer_output_);
    if (outer_output_.failed) {
      out.failed = true;
      out.failure_message = "outer " + outer_->type() + ": " + outer_output_.failure_message;
      return;
    }
    if (rate_from_difference_ && outer_ran_ && t > last_outer_time_) {
      desired_rate_ = (outer_output_.command - desired_) / (t - last_outer_time_);
    } else {
      desired_rate_.setZero();
    }
    desired_ = outer_output_.command;
    last_outer_time_ = t;
    outer_ran_ = true;
    // Next outer tick: the first multiple of the period after now (skips missed ones).
    if (outer_period_ > 0) {
      while (first_outer_time_ + static_cast<double>(outer_ticks_) * outer_period_ <= t + slack) ++outer_ticks_;
    }
    out.solver = outer_output_.solver;
    out.predicted_poses = outer_output_.predicted_poses;
  } else {
    out.solver.present = false;  // no solve this tick: metrics count each solve once
  }

  inner_output_.failed = false;
  inner_->Compute(ControllerInput{in.observation, in.reference, &desired_, &desired_rate_}, inner_output_);
  if (inner_output_.failed) {
    out.failed = true;
    out.failure_message = "inner " + inner_->type() + ": " + inner_output_.failure_message;
    return;
  }
  out.command = inner_output_.command;
  Eigen::Index k = 0;
  out.diagnostics[k++] = desired_[0];
  out.diagnostics[k++] = desired_[1];
  out.diagnostics[k++] = desired_rate_[0];
  out.diagnostics[k++] = desired_rate_[1];
  for (Eigen::Index i = 0; i < outer_output_.diagnostics.size(); ++i) out.diagnostics[k++] = outer_output_.diagnostics[i];
  for (Eigen::Index i = 0; i < inner_output_.diagnostics.size(); ++i) out.diagnostics[k++] = inner_output_.diagnostics[i];
  if (tube_outer_) {
    const double size = tube_outer_->input_tube_size();
    const double command = tube_outer_->InputTubeMeasure(desired_[0], desired_[1]) / size;
    const Eigen::VectorXd& velocity = in.observation.velocity;
    const double actual = velocity.size() >= 2 ? tube_outer_->InputTubeMeasure(velocity[0], velocity[1]) / size : 0.0;
    const double interval = t - last_tick_time_;
    if (command > 1.0 + kTubeTolerance) command_outside_s_ += interval;
    if (actual > 1.0 + kTubeTolerance) actual_outside_s_ += interval;
    last_tick_time_ = t;
    out.diagnostics[k++] = command;
    out.diagnostics[k++] = actual;
    out.diagnostics[k++] = command_outside_s_;
    out.diagnostics[k++] = actual_outside_s_;
  }
}

nlohmann::json CascadeController::parameters() const {
  nlohmann::json params = params_;
  params["outer"] = {{"type", outer_->type()}, {"params", outer_->parameters()}};
  params["inner"] = {{"type", inner_->type()}, {"params", inner_->parameters()}};
  return params;
}

ValidationIssues CascadeController::ValidateChanges(const nlohmann::json& changes, const std::string& pointer) const {
  ValidationIssues issues;
  if (!changes.is_object()) {
    issues.Add(pointer, "must be an object {\"outer\": {...}, \"inner\": {...}}", &changes);
    return issues;
  }
  for (const auto& [key, value] : changes.items()) {
    const std::string field = pointer + "/" + PointerToken(key);
    if (key == "outer") {
      issues.Append(outer_->ValidateChanges(value, field));
    } else if (key == "inner") {
      issues.Append(inner_->ValidateChanges(value, field));
    } else if (Schema().Find(key)) {
      issues.Add(field, "cannot be changed while the run goes (not tunable)", &value);
    } else {
      issues.Add(field, "is not a known key (known: outer, inner)");
    }
  }
  return issues;
}

void CascadeController::ApplyChanges(const nlohmann::json& changes) {
  if (auto it = changes.find("outer"); it != changes.end()) outer_->ApplyChanges(*it);
  if (auto it = changes.find("inner"); it != changes.end()) inner_->ApplyChanges(*it);
}

ControllerCatalog::Entry CascadeEntry() {
  return ControllerEntry<CascadeController>(
      "cascade", {},  // no needs of its own: it checks its outer and inner when it builds them
      "Paper 000 Fig. 1: an outer kinematic law (kanayama, rmpc) produces [v_d, ω_d] at its own period "
      "(zero-order hold) and an inner dynamic law (computed-torque) tracks it every tick, with ν̇_d "
      "estimated by a backward difference of the outer's outputs (or 0). Nested {\"type\", \"params\"} "
      "specs; live changes as {\"outer\": {...}, \"inner\": {...}}.");
}

}  // namespace wmrlab
