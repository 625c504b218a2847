#include "sim/group_plant.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "sim/catalog.h"

namespace wmrlab {

namespace {

// 32: bench_formation runs 20; the per-step minimum distance is O(R²) and every robot adds its own
// channels and, under formation-dmpc, one MPC per tick, so the bound keeps a run's cost sensible.
constexpr int kMaxRobots = 32;
const char* const kMemberTypes[] = {"unicycle", "diffdrive"};

std::string Prefix(int k) { return k == 0 ? "" : "r" + std::to_string(k) + "_"; }

// Paper 001's run: leader [0, 0, π/2], follower [1, −1, π/2] at L = 0.5, ψ = 3π/2.
nlohmann::json DefaultRobots() {
  return nlohmann::json::array({
      {{"plant", {{"type", "unicycle"}, {"params", {{"initial_pose", {0.0, 0.0, M_PI / 2}}}}}}},
      {{"plant", {{"type", "unicycle"}, {"params", {{"initial_pose", {1.0, -1.0, M_PI / 2}}}}}},
       {"leader", 0},
       {"distance", 0.5},
       {"bearing", 3.0 * M_PI / 2.0}},
  });
}

const ParameterSchema& Schema() {
  static const ParameterSchema schema{
      ObjectArray("robots",
                  "the robots, lead first: [{\"plant\": {\"type\": \"unicycle\" | \"diffdrive\", \"params\": {...}}, "
                  "\"leader\": i (< own index; default the previous robot), \"distance\": L (m), \"bearing\": ψ "
                  "(rad)}]; robot 0 has no leader and follows the reference",
                  DefaultRobots()),
  };
  return schema;
}

const ParameterSchema& LinkSchema() {
  static const ParameterSchema schema{
      AtLeast(Integer("leader", 0, "index of this robot's leader (a robot listed earlier)"), 0),
      Positive(Real("distance", 0.5, "m", "desired distance L to the leader")),
      Between(Real("bearing", 3.0 * M_PI / 2.0, "rad",
                   "desired bearing ψ of the slot from the leader's heading (counter-clockwise)"),
              -2.0 * M_PI, 2.0 * M_PI),
  };
  return schema;
}

nlohmann::json ResolveRobot(const nlohmann::json& robot, int k, const std::string& pointer, ValidationIssues& issues) {
  nlohmann::json resolved = nlohmann::json::object();
  for (const auto& [key, value] : robot.items()) {
    const bool known = key == "plant" || (k > 0 && (key == "leader" || key == "distance" || key == "bearing"));
    if (!known)
      issues.Add(pointer + "/" + PointerToken(key),
                 k == 0 ? "is not a known key of the lead robot (known: plant)"
                        : "is not a known key (known: plant, leader, distance, bearing)");
  }
  const auto plant = robot.find("plant");
  if (plant == robot.end()) {
    issues.Add(pointer + "/plant", "is required ({\"type\": \"unicycle\" | \"diffdrive\", \"params\": {...}})");
  } else {
    const auto type = plant->is_object() ? plant->find("type") : plant->end();
    const bool member_type = type != plant->end() && type->is_string() &&
                             std::find(std::begin(kMemberTypes), std::end(kMemberTypes), type->get<std::string>()) !=
                                 std::end(kMemberTypes);
    if (plant->is_object() && type != plant->end() && type->is_string() && !member_type)
      issues.Add(pointer + "/plant/type", "must be one of: unicycle, diffdrive (a group's robots)", &*type);
    else
      resolved["plant"] = Plants().ResolveSpec(*plant, pointer + "/plant", issues);
  }
  if (k == 0) return resolved;
  nlohmann::json link = nlohmann::json::object();
  for (const char* key : {"leader", "distance", "bearing"})
    if (robot.contains(key)) link[key] = robot[key];
  if (!link.contains("leader")) link["leader"] = k - 1;  // a chain unless told otherwise
  const nlohmann::json checked = LinkSchema().Resolve(link, pointer, issues);
  if (checked.contains("leader") && checked["leader"].is_number_integer() && checked["leader"].get<int>() >= k)
    issues.Add(pointer + "/leader", "must be the index of a robot listed before this one (< " + std::to_string(k) + ")",
               &checked["leader"]);
  for (const auto& [key, value] : checked.items()) resolved[key] = value;
  return resolved;
}

nlohmann::json Resolve(const nlohmann::json& params, const std::string& pointer, ValidationIssues& issues) {
  nlohmann::json resolved = Schema().Resolve(params, pointer, issues);
  if (!resolved.contains("robots") || !resolved["robots"].is_array()) return resolved;
  const nlohmann::json& robots = resolved["robots"];
  const std::string robots_pointer = pointer + "/robots";
  if (robots.size() < 2 || robots.size() > static_cast<std::size_t>(kMaxRobots)) {
    issues.Add(robots_pointer, "must list between 2 and " + std::to_string(kMaxRobots) + " robots", &robots);
    return resolved;
  }
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t k = 0; k < robots.size(); ++k)
    out.push_back(ResolveRobot(robots[k], static_cast<int>(k), robots_pointer + "/" + std::to_string(k), issues));
  resolved["robots"] = std::move(out);
  return resolved;
}

// The members' channels, each prefixed with its robot (the lead keeps the bare names), then
// the formation errors of the followers and the smallest distance between two robots.
DeclaredPlant::Channels GroupChannels(const std::vector<std::unique_ptr<Plant>>& robots) {
  DeclaredPlant::Channels channels;
  const auto add = [](const std::string& prefix, const std::vector<std::string>& names,
                      const std::vector<std::string>& units, std::vector<ChannelSpec>& out) {
    for (std::size_t i = 0; i < names.size(); ++i) out.push_back({prefix + names[i], i < units.size() ? units[i] : ""});
  };
  for (std::size_t k = 0; k < robots.size(); ++k) {
    const Plant& member = *robots[k];
    const PlantChannelLists units = member.channel_units();
    add(Prefix(static_cast<int>(k)), member.state_names(), units.state, channels.state);
    add(Prefix(static_cast<int>(k)), member.input_names(), units.input, channels.input);
    if (k > 0) channels.output.push_back({"formation_error_r" + std::to_string(k), "m"});
  }
  channels.output.push_back({"min_distance", "m"});
  return channels;
}

}  // namespace

Eigen::Vector3d FormationSlot(const Eigen::Vector3d& leader_pose, const FormationLink& link) {
  const double angle = link.bearing + leader_pose.z();
  return {leader_pose.x() + link.distance * std::cos(angle), leader_pose.y() + link.distance * std::sin(angle),
          leader_pose.z()};
}

GroupPlant::GroupPlant(std::vector<std::unique_ptr<Plant>> robots, std::vector<FormationLink> links,
                       nlohmann::json resolved_params)
    : DeclaredPlant("group", GroupChannels(robots), std::move(resolved_params)),
      robots_(std::move(robots)),
      links_(std::move(links)) {
  const int n = robot_count();
  int state_offset = 0, input_offset = 0;
  for (int k = 0; k < n; ++k) {
    const Plant& member = robot(k);
    state_offsets_.push_back(state_offset);
    input_offsets_.push_back(input_offset);
    state_offset += member.state_size();
    input_offset += member.input_size();
    member_state_.emplace_back(Eigen::VectorXd::Zero(member.state_size()));
    member_input_.emplace_back(Eigen::VectorXd::Zero(member.input_size()));
    member_derivative_.emplace_back(Eigen::VectorXd::Zero(member.state_size()));
    member_observation_.emplace_back();
  }
  poses_.setZero(3 * n);
}

Eigen::VectorXd GroupPlant::InitialState() const {
  Eigen::VectorXd x(state_size());
  for (int k = 0; k < robot_count(); ++k) x.segment(state_offset(k), robot(k).state_size()) = robot(k).InitialState();
  return x;
}

void GroupPlant::Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                            const PlantDisturbance& disturbance, Eigen::VectorXd& dx) const {
  for (int k = 0; k < robot_count(); ++k) {
    const auto s = static_cast<std::size_t>(k);
    const Plant& member = robot(k);
    member_state_[s] = x.segment(state_offset(k), member.state_size());
    member_input_[s] = u.segment(input_offset(k), member.input_size());
    member.Derivative(t, member_state_[s], member_input_[s], disturbance, member_derivative_[s]);
    dx.segment(state_offset(k), member.state_size()) = member_derivative_[s];
  }
}

void GroupPlant::SaturateInput(Eigen::VectorXd& u) const {
  for (int k = 0; k < robot_count(); ++k) {
    const auto s = static_cast<std::size_t>(k);
    const Plant& member = robot(k);
    member_input_[s] = u.segment(input_offset(k), member.input_size());
    member.SaturateInput(member_input_[s]);
    u.segment(input_offset(k), member.input_size()) = member_input_[s];
  }
}

std::vector<FormationLink> ReadFormationLinks(const nlohmann::json& params) {
  std::vector<FormationLink> links;
  for (const auto& robot : params.at("robots")) {
    FormationLink link;
    if (robot.contains("leader")) {
      link.leader = robot.at("leader").get<int>();
      link.distance = robot.at("distance").get<double>();
      link.bearing = robot.at("bearing").get<double>();
    }
    links.push_back(link);
  }
  return links;
}

PlantPorts GroupPlant::ports() const {
  PlantPorts ports = robot(0).ports();
  for (int k = 1; k < robot_count(); ++k)
    if (robot(k).ports().command != ports.command) ports.command = "mixed inputs";
  ports.command += " per robot";
  ports.measured.push_back(kRobotPosesSignal);
  return ports;
}

void GroupPlant::Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
                         Observation& out) const {
  const int n = robot_count();
  out.extra.resize(3 * n);
  for (int k = 0; k < n; ++k) {
    const auto s = static_cast<std::size_t>(k);
    const Plant& member = robot(k);
    member_state_[s] = x.segment(state_offset(k), member.state_size());
    // Distinct observation numbers per robot: every robot draws its own noise.
    member.Observe(t, member_state_[s], noise, index * static_cast<std::uint64_t>(n) + static_cast<std::uint64_t>(k),
                   member_observation_[s]);
    out.extra.segment<3>(3 * k) = member_observation_[s].pose;
  }
  out.t = t;
  out.pose = member_observation_[0].pose;
  out.velocity = member_observation_[0].velocity;
}

bool GroupPlant::WithinBounds(const Eigen::VectorXd& x) const {
  for (int k = 0; k < robot_count(); ++k) {
    const auto s = static_cast<std::size_t>(k);
    member_state_[s] = x.segment(state_offset(k), robot(k).state_size());
    if (!robot(k).WithinBounds(member_state_[s])) return false;
  }
  return true;
}

double GroupPlant::KineticEnergy(const Eigen::VectorXd& x) const {
  double total = 0.0;
  for (int k = 0; k < robot_count(); ++k) {
    const auto s = static_cast<std::size_t>(k);
    member_state_[s] = x.segment(state_offset(k), robot(k).state_size());
    total += robot(k).KineticEnergy(member_state_[s]);  // NaN as soon as one robot has none
  }
  return total;
}

double GroupPlant::FormationError(const Eigen::VectorXd& poses, int k) const {
  const FormationLink& l = link(k);
  const Eigen::Vector3d slot = FormationSlot(poses.segment<3>(3 * l.leader), l);
  return std::hypot(poses[3 * k] - slot.x(), poses[3 * k + 1] - slot.y());
}

double GroupPlant::MinimumDistance(const Eigen::VectorXd& poses) const {
  double smallest = std::numeric_limits<double>::infinity();
  for (int i = 0; i < robot_count(); ++i)
    for (int j = i + 1; j < robot_count(); ++j)
      smallest = std::min(smallest, std::hypot(poses[3 * i] - poses[3 * j], poses[3 * i + 1] - poses[3 * j + 1]));
  return smallest;
}

void GroupPlant::Outputs(double t, const Eigen::VectorXd& x, std::span<double> out) const {
  (void)t;
  for (int k = 0; k < robot_count(); ++k) poses_.segment<3>(3 * k) = RobotPose(x, k);
  std::size_t next = 0;
  for (int k = 1; k < robot_count(); ++k) out[next++] = FormationError(poses_, k);
  out[next] = MinimumDistance(poses_);
}

PlantCatalog::Entry GroupPlantEntry() {
  PlantCatalog::Entry entry;
  entry.name = "group";
  entry.description =
      "P5: a group of robots (paper 001): robot 0 follows the reference, every other robot keeps a distance L and a "
      "bearing psi to its own leader (a chain or a tree); slot = leader pose moved by L at angle psi + theta_leader. "
      "Each robot is a unicycle or a diffdrive. Channels: every robot's state and inputs (robot k prefixed r<k>_), "
      "formation_error_r<k> for each follower and min_distance between robots.";
  entry.schema = Schema();
  entry.resolve = &Resolve;
  entry.make = [](const nlohmann::json& p) -> std::unique_ptr<Plant> {
    std::vector<std::unique_ptr<Plant>> robots;
    for (const auto& robot : p.at("robots")) {
      const auto& spec = robot.at("plant");
      robots.push_back(Plants().Find(spec.at("type").get<std::string>())->make(spec.at("params")));
    }
    return std::make_unique<GroupPlant>(std::move(robots), ReadFormationLinks(p), p);
  };
  return entry;
}

}  // namespace wmrlab
