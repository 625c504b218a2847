#pragma once
// The 3D scene of a run for Foxglove's 3D panel, drawn as web/js/canvas_view.js and the hooks of
// web/js/scenes/ draw the dashboard's top view: the reference path (grey, dashed there), each
// robot's trail and body with its heading (blue for the lead, the group palette for followers),
// the reference pose as a ghost, formation links and slots (group plants), the estimated pose,
// the look-ahead point, the end effector with its trail and its reference in 3D (wmm), the wall
// (wmm's wall_x), the MPC horizon (orange) when the live sample carries it.
//
// ScenePlan is what the channel layout and the scenario say once (which channel holds what);
// the entity builders write foxglove.SceneEntity JSON: as a DOM for the /scene/static message
// (once a run), as text appended to a string for the per-sample /scene messages (no DOM per
// sample: it was most of the MCAP export's time). Trails are cut into segments: a segment is
// sent ONCE, when it closes, every kTrailPeriodNs of simulated time (or after
// kTrailSegmentPoints points), as entity "<trail>/<n>" with lifetime 0 (it stays drawn), the
// next one starting at its last point so that they join. So a /scene message carries a trail's
// new points about ten times a simulated second, and the markers otherwise: its size is bounded
// however long the run, and every trail point is sent about once. The drawn trail lags the robot
// by at most one period. A player that seeks shows the trail from the last segment on.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/group_plant.h"

namespace wmrlab {

inline constexpr std::uint64_t kTrailPeriodNs = 100000000;  // 0.1 s of simulated time
inline constexpr std::size_t kTrailSegmentPoints = 256;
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

// A double as JSON text, exactly (shortest round-trip form); null when not finite, which the
// Foxglove schemas' number fields take. For /state and the transforms, which carry samples
// bit for bit.
void AppendExactNumber(std::string& out, double value);

// The same pieces as JSON text appended to `out`, numbers rounded as above (non-finite: null).
void AppendSceneNumber(std::string& out, double value);  // rounded to 1 µm
void AppendSceneTime(std::string& out, std::uint64_t ns);
void AppendScenePoint(std::string& out, double x, double y, double z);
void AppendSceneColor(std::string& out, const SceneColor& color);
void AppendScenePose(std::string& out, double x, double y, double z, double yaw);
// `points`: the comma-separated point objects (AppendScenePoint's text).
void AppendSceneLine(std::string& out, std::string_view points, const SceneColor& color, double thickness, int type = 0);
void AppendSceneArrow(std::string& out, double x, double y, double z, double yaw, double length, const SceneColor& color);
void AppendSceneSphere(std::string& out, double x, double y, double z, double diameter, const SceneColor& color);
// One entity of frame "world" (every list present, as SceneEntity writes it); `arrows`,
// `spheres`, `lines`: the comma-separated items of those lists (the others are empty).
void AppendSceneEntity(std::string& out, std::uint64_t ns, std::string_view id, std::string_view arrows,
                       std::string_view spheres, std::string_view lines);

}  // namespace wmrlab
