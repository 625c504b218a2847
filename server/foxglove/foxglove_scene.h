#pragma once
// The 3D scene of a run for Foxglove's 3D panel, drawn as web/js/canvas_view.js and the hooks of
// web/js/scenes/ draw the dashboard's top view: the reference path (grey, dashed there), each
// robot's trail and body with its heading (blue for the lead, the group palette for followers),
// the reference pose as a ghost, formation links and slots (group plants), the estimated pose,
// the look-ahead point, the end effector with its trail and its reference in 3D (wmm), the wall
// (wmm's wall_x), the MPC horizon (orange) when the live sample carries it.
//
// ScenePlan is what the channel layout and the scenario say once (which channel holds what);
// the entity builders write foxglove.SceneEntity JSON. Trails are cut into blocks of
// kTrailBlockPoints samples: each /scene message carries only the open block of each trail
// (entity id "<trail>/<block>", lifetime 0, so the closed blocks stay drawn), which keeps a
// message's size bounded however long the run, where a whole-trail entity would grow without
// end. A player that seeks shows the trail from the open block on.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/group_plant.h"

namespace wmrlab {

inline constexpr std::size_t kTrailBlockPoints = 16;
// Points of the static reference path, sampled evenly over the scenario's duration.
inline constexpr std::size_t kReferencePathPoints = 1000;

struct SceneColor {
  double r = 0, g = 0, b = 0, a = 1;
};
SceneColor ColorFromHex(const char* hex, double alpha = 1.0);  // "#1f77b4"

struct ScenePlan {
  struct Robot {
    int x = -1, y = -1, theta = -1;  // layout indices
    std::string frame;               // robot_<i>
    SceneColor color;
  };
  // A path drawn from channels, sample by sample (z = -1: in the ground plane).
  struct Trail {
    std::string id;
    int x = -1, y = -1, z = -1;
    SceneColor color;
    double thickness = 0;  // m
  };
  // A pose or point drawn at the latest sample (theta = -1: a point, no heading).
  struct Marker {
    std::string id;
    int x = -1, y = -1, z = -1, theta = -1;
    SceneColor color;
  };
  std::vector<Robot> robots;
  std::vector<FormationLink> links;  // per robot (leader -1 for the lead); empty unless a group
  std::vector<Trail> trails;
  std::vector<Marker> markers;
  std::vector<Eigen::Vector2d> reference_path;  // empty when the reference cannot be built
  std::optional<double> wall_x;                 // m
  double robot_size = 0.15;                     // m: the body diameter, from the scene's extent
  double extent_min_y = -1, extent_max_y = 1;   // m: the reference path's y range (for the wall)
};

// From the run's scenario and its channel names.
ScenePlan MakeScenePlan(const nlohmann::json& scenario, const std::vector<std::string>& names);

// Nanoseconds of simulated time `t` seconds (negative and non-finite times give 0): the log time
// of a sample's messages and the timestamps inside them.
std::uint64_t SimulatedTimeNs(double t);

// foxglove.SceneEntity JSON pieces. Their coordinates are rounded to 1 µm (and quaternions to
// 1e-6): far below what a 3D panel can show, and about half the text of a double's 17 digits.
// /state keeps every value exact.
nlohmann::json SceneTime(std::uint64_t ns);
nlohmann::json ScenePose(double x, double y, double z, double yaw);
nlohmann::json SceneEntity(std::uint64_t ns, const std::string& frame_id, const std::string& id, bool frame_locked = false);
nlohmann::json SceneColorJson(const SceneColor& color);
nlohmann::json ScenePoint(double x, double y, double z);
// A line strip through `points` ([x, y, z] arrays), `thickness` in metres.
nlohmann::json SceneLine(nlohmann::json points, const SceneColor& color, double thickness, int type = 0);
nlohmann::json SceneArrow(double x, double y, double z, double yaw, double length, const SceneColor& color);
nlohmann::json SceneSphere(double x, double y, double z, double diameter, const SceneColor& color);

// The /scene/static entities: reference path, robot bodies (frame-locked to robot_<i>), wall.
nlohmann::json StaticSceneEntities(const ScenePlan& plan, std::uint64_t ns);

}  // namespace wmrlab
