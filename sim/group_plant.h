#pragma once
// P5 `group`: several robots, one lead robot on the run's reference and followers that each keep
// a distance L and a bearing ψ to their own leader (paper 001, section 2.1; docs/models.md P5).
//
// Robots (2 to 32; more is a validation error naming the bound): robot 0 is the lead; robot k ≥ 1 names its leader i < k (so the leaders form a chain or
// a tree and never a cycle), a distance L_k > 0 and a bearing ψ_k. Each robot is a `unicycle`
// (P1) or a `diffdrive` (P2) with its own parameters. The follower's slot is its leader's pose
// moved by L at the angle ψ + θ_i, with the leader's heading:
//   slot_k = [x_i + L cos(ψ + θ_i),  y_i + L sin(ψ + θ_i),  θ_i]
// State: the robots' states one after the other; input: their inputs one after the other. The
// lead robot keeps the single-robot channel names (x, y, theta, u0, u1, ...), so everything that
// reads a robot's pose still sees the lead; robot k's channels are prefixed "r<k>_" (r1_x, r1_u0).
// Disturbances act on every robot alike (each reads the PlantDisturbance fields it has).
// Sensors: Observation.pose (and .velocity) are the lead's; Observation.extra holds every
// robot's observed pose [x_0, y_0, θ_0, x_1, ...] (3N values), each with its own noise draws.
// Outputs (recorded and summarised in the metrics): formation_error_r<k> = ‖p_k − slot_k‖ [m]
// for every follower, and min_distance = the smallest distance between two robots [m].
//
// The member plants' interfaces take whole vectors, so the group copies each robot's slice into
// preallocated scratch vectors: Derivative and Observe do not allocate, but one GroupPlant must
// not be stepped from two threads at once (the loop never does).

#include <memory>
#include <string>
#include <vector>

#include "sim/catalog.h"
#include "sim/plant.h"

namespace wmrlab {

// Follower k's place in the formation; the lead robot has leader −1.
struct FormationLink {
  int leader = -1;
  double distance = 0.0;  // L [m]
  double bearing = 0.0;   // ψ [rad], from the leader's heading, counter-clockwise
};

// The links of a group's resolved parameters, robot by robot (also what formation controllers
// read, controllers/models/plant_models.h).
std::vector<FormationLink> ReadFormationLinks(const nlohmann::json& params);

// The slot of a follower of `leader_pose` (see above).
Eigen::Vector3d FormationSlot(const Eigen::Vector3d& leader_pose, const FormationLink& link);

class GroupPlant final : public DeclaredPlant {
 public:
  GroupPlant(std::vector<std::unique_ptr<Plant>> robots, std::vector<FormationLink> links,
             nlohmann::json resolved_params);

  // Each member's command kind + " per robot" when all agree; the lead's signals and robot poses.
  PlantPorts ports() const override;
  Eigen::VectorXd InitialState() const override;
  void Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u, const PlantDisturbance& disturbance,
                  Eigen::VectorXd& dx) const override;
  void SaturateInput(Eigen::VectorXd& u) const override;
  void Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
               Observation& out) const override;
  Eigen::Vector3d Pose(const Eigen::VectorXd& x) const override { return RobotPose(x, 0); }
  bool WithinBounds(const Eigen::VectorXd& x) const override;
  double KineticEnergy(const Eigen::VectorXd& x) const override;
  void Outputs(double t, const Eigen::VectorXd& x, std::span<double> out) const override;

  int robot_count() const { return static_cast<int>(robots_.size()); }
  const Plant& robot(int k) const { return *robots_[static_cast<std::size_t>(k)]; }
  const FormationLink& link(int k) const { return links_[static_cast<std::size_t>(k)]; }
  int state_offset(int k) const { return state_offsets_[static_cast<std::size_t>(k)]; }
  int input_offset(int k) const { return input_offsets_[static_cast<std::size_t>(k)]; }
  // Robot k's true pose (every member's state starts with [x, y, θ]).
  Eigen::Vector3d RobotPose(const Eigen::VectorXd& x, int k) const { return x.segment<3>(state_offset(k)); }
  // ‖p_k − slot_k‖ for a follower k ≥ 1, from the robots' poses (3N values as in Observation.extra).
  double FormationError(const Eigen::VectorXd& poses, int k) const;
  // The smallest distance between two robots, from the robots' poses.
  double MinimumDistance(const Eigen::VectorXd& poses) const;

 private:
  std::vector<std::unique_ptr<Plant>> robots_;
  std::vector<FormationLink> links_;
  std::vector<int> state_offsets_, input_offsets_;
  // Scratch for the members' whole-vector interfaces (see the header comment).
  mutable std::vector<Eigen::VectorXd> member_state_, member_input_, member_derivative_;
  mutable std::vector<Observation> member_observation_;
  mutable Eigen::VectorXd poses_;
};

// P5 `group` in the plant catalog (sim/plant_catalog.cc).
PlantCatalog::Entry GroupPlantEntry();

}  // namespace wmrlab
