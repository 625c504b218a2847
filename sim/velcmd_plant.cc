#include "sim/velcmd_plant.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "sim/catalog.h"

namespace wmrlab {

namespace {
// Smoothing of the Coulomb-like term: a true sign() would make RK4 chatter around v = 0.
constexpr double kFrictionSmoothing = 1e-3;
constexpr std::size_t kPayloadColumns = 5;  // t, θ1, θ2, p2, p4

std::string FormatSeconds(double value) {
  std::ostringstream out;
  out.precision(12);
  out << value;
  return out.str();
}
}  // namespace

VelcmdPlant::VelcmdPlant(VelcmdParams params, nlohmann::json resolved_params)
    : PoseVelocityPlant("velcmd",
                        {{{"x", "m"}, {"y", "m"}, {"theta", "rad"}, {"v", "m/s"}, {"omega", "rad/s"}},
                         {{"u0", "m/s"}, {"u1", "rad/s"}}},
                        std::move(resolved_params), kBodyVelocities, params.measure_velocity),
      params_(std::move(params)) {
  VelcmdDynamics current = params_.dynamics;
  for (const auto& step : params_.payload_steps) {
    current.theta1 = step.theta1;
    current.theta2 = step.theta2;
    current.p2 = step.p2;
    current.p4 = step.p4;
    step_dynamics_.push_back(current);
  }
}

Eigen::VectorXd VelcmdPlant::InitialState() const {
  Eigen::VectorXd x(5);
  x << params_.initial_pose, params_.initial_velocity;
  return x;
}

const VelcmdDynamics& VelcmdPlant::DynamicsAt(double t) const {
  // Few steps: a linear scan from the end is cheaper than a search and allocates nothing.
  for (std::size_t i = params_.payload_steps.size(); i > 0; --i)
    if (t >= params_.payload_steps[i - 1].time) return step_dynamics_[i - 1];
  return params_.dynamics;
}

Eigen::Vector2d VelcmdPlant::Unstructured(double t, const Eigen::Vector2d& velocity) const {
  Eigen::Vector2d delta;
  for (int i = 0; i < 2; ++i)
    delta[i] = params_.unstructured_amplitude[i] * std::sin(params_.unstructured_frequency[i] * t) -
               params_.coulomb_friction[i] * std::tanh(velocity[i] / kFrictionSmoothing);
  return delta;
}

void VelcmdPlant::Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                             const PlantDisturbance& disturbance, Eigen::VectorXd& dx) const {
  const VelcmdDynamics& p = DynamicsAt(t);
  const double v1 = x[3], v2 = x[4];
  const Eigen::Vector2d delta = Unstructured(t, Eigen::Vector2d(v1, v2)) + disturbance.torque;
  dx[0] = v1 * std::cos(x[2]) + disturbance.pose_rate[0];
  dx[1] = v1 * std::sin(x[2]) + disturbance.pose_rate[1];
  dx[2] = v2 + disturbance.pose_rate[2];
  dx[3] = p.p1 * v2 * v2 - p.p2 * v1 + p.theta1 * u[0] + delta[0];
  dx[4] = -p.p3 * v1 * v2 - p.p4 * v2 + p.theta2 * u[1] + delta[1];
}

void VelcmdPlant::SaturateInput(Eigen::VectorXd& u) const {
  for (int i = 0; i < 2; ++i)
    if (params_.max_command[i] > 0) u[i] = std::clamp(u[i], -params_.max_command[i], params_.max_command[i]);
}

namespace {

ParameterSchema VelcmdSchema() {
  return ParameterSchema{
      Positive(Real("theta1", 4.0, "1/s", "input gain of v1: v1' = ... + theta1 v1_ref")),
      Positive(Real("theta2", 4.0, "1/s", "input gain of v2: v2' = ... + theta2 v2_ref")),
      Real("p1", -0.002, "m/rad^2", "centripetal coupling: v1' = p1 v2^2 + ..."),
      Real("p2", 4.0, "1/s", "damping of v1: v1' = ... - p2 v1"),
      Real("p3", 0.01, "1/m", "Coriolis coupling: v2' = -p3 v1 v2 + ..."),
      Real("p4", 4.3, "1/s", "damping of v2: v2' = ... - p4 v2"),
      Table("payload_steps",
            "rows [t, theta1, theta2, p2, p4]: from time t (s) on these constants replace the previous ones "
            "(loading or unloading the robot); rows in increasing t"),
      RealArray("unstructured_amplitude", {0.0, 0.0}, 2, "m/s^2, rad/s^2",
                "amplitudes A of the bounded unstructured terms A sin(w t) on [v1', v2']"),
      RealArray("unstructured_frequency", {0.0, 0.0}, 2, "rad/s", "frequencies w of the unstructured terms"),
      AtLeast(RealArray("coulomb_friction", {0.0, 0.0}, 2, "m/s^2, rad/s^2",
                        "Coulomb-like friction f tanh(v / 1e-3) subtracted from [v1', v2']"),
              0.0),
      AtLeast(RealArray("max_command", {0.0, 0.0}, 2, "m/s, rad/s", "saturation of |v1_ref|, |v2_ref|; 0 = none"), 0.0),
      RealArray("initial_pose", {0.0, 0.0, 0.0}, 3, "m, m, rad", "start pose [x, y, phi]"),
      RealArray("initial_velocity", {0.0, 0.0}, 2, "m/s, rad/s", "start velocity [v1, v2]"),
      Boolean("measure_velocity", true, "the sensors report [v1, v2] as well as the pose (paper 002, Assumption 1)"),
  };
}

// Schema resolution plus the rules of the payload table: 5 columns, time >= 0 and increasing,
// positive input gains.
nlohmann::json ResolveVelcmd(const ParameterSchema& schema, const nlohmann::json& params, const std::string& pointer,
                             ValidationIssues& issues) {
  nlohmann::json resolved = schema.Resolve(params, pointer, issues);
  if (!resolved.contains("payload_steps")) return resolved;
  const nlohmann::json& rows = resolved["payload_steps"];
  double previous_time = -1.0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string row_pointer = pointer + "/payload_steps/" + std::to_string(i);
    const nlohmann::json& row = rows[i];
    if (row.size() != kPayloadColumns) {
      issues.Add(row_pointer, "must have 5 numbers [t, theta1, theta2, p2, p4]", &row);
      continue;
    }
    const double time = row[0].get<double>();
    if (time < 0) issues.Add(row_pointer + "/0", "must be >= 0 (time of the payload change, s)", &row[0]);
    if (i > 0 && time <= previous_time)
      issues.Add(row_pointer + "/0", "must be greater than the previous row's time (" + FormatSeconds(previous_time) + " s)",
                 &row[0]);
    previous_time = std::max(previous_time, time);
    for (std::size_t column : {std::size_t{1}, std::size_t{2}})
      if (!(row[column].get<double>() > 0))
        issues.Add(row_pointer + "/" + std::to_string(column), "must be > 0 (an input gain theta)", &row[column]);
  }
  return resolved;
}

}  // namespace

PlantCatalog::Entry VelcmdPlantEntry() {
  PlantCatalog::Entry entry;
  entry.name = "velcmd";
  entry.description =
      "P3: velocity-commanded dynamic robot (paper 002 eq. 56): x' = v1 cos(phi), y' = v1 sin(phi), phi' = v2, "
      "v1' = p1 v2^2 - p2 v1 + theta1 v1_ref + d1, v2' = -p3 v1 v2 - p4 v2 + theta2 v2_ref + d2; input the "
      "velocity references [v1_ref, v2_ref]. Constants unknown to the controller, payload changes as steps of "
      "theta1, theta2, p2, p4 at given times, bounded unstructured terms (sinusoids, Coulomb-like friction, and "
      "the scenario's disturbances with target torque read as [d1, d2] accelerations).";
  entry.schema = VelcmdSchema();
  entry.resolve = [schema = entry.schema](const nlohmann::json& params, const std::string& pointer,
                                          ValidationIssues& issues) {
    return ResolveVelcmd(schema, params, pointer, issues);
  };
  entry.make = [](const nlohmann::json& p) -> std::unique_ptr<Plant> {
    VelcmdParams params;
    params.dynamics.theta1 = p.at("theta1").get<double>();
    params.dynamics.theta2 = p.at("theta2").get<double>();
    params.dynamics.p1 = p.at("p1").get<double>();
    params.dynamics.p2 = p.at("p2").get<double>();
    params.dynamics.p3 = p.at("p3").get<double>();
    params.dynamics.p4 = p.at("p4").get<double>();
    for (const auto& row : ReadTable(p.at("payload_steps"))) {
      PayloadStep step;
      step.time = row.at(0);
      step.theta1 = row.at(1);
      step.theta2 = row.at(2);
      step.p2 = row.at(3);
      step.p4 = row.at(4);
      params.payload_steps.push_back(step);
    }
    auto read2 = [&](const char* name) {
      const auto values = ReadRealArray(p.at(name));
      return Eigen::Vector2d(values[0], values[1]);
    };
    params.unstructured_amplitude = read2("unstructured_amplitude");
    params.unstructured_frequency = read2("unstructured_frequency");
    params.coulomb_friction = read2("coulomb_friction");
    params.max_command = read2("max_command");
    params.initial_velocity = read2("initial_velocity");
    const auto pose = ReadRealArray(p.at("initial_pose"));
    params.initial_pose = {pose[0], pose[1], pose[2]};
    params.measure_velocity = p.at("measure_velocity").get<bool>();
    return std::make_unique<VelcmdPlant>(params, p);
  };
  return entry;
}

}  // namespace wmrlab
