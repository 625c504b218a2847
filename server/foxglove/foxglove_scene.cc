#include "server/foxglove/foxglove_scene.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <exception>

#include "sim/catalog.h"

namespace wmrlab {
namespace {

using nlohmann::json;

// The canvas's colours (web/js/run_view.js, web/js/scenes/*.js).
constexpr const char* kLeadColor = "#1f77b4";
constexpr const char* kReferenceColor = "#9aa3af";
constexpr const char* kGhostColor = "#6b7280";
constexpr const char* kEstimateColor = "#e377c2";
constexpr const char* kLookAheadColor = "#ff7f0e";
constexpr const char* kEndEffectorColor = "#d62728";
constexpr const char* kFollowerColors[] = {"#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2",
                                           "#17becf", "#bcbd22", "#ff7f0e", "#7f7f7f"};

int Index(const std::vector<std::string>& names, const std::string& name) {
  auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

// `head` k `tail`, appended piece by piece: GCC 12 at -O3 warns falsely (-Wrestrict) on
// "literal" + std::to_string(k) once inlined here.
std::string Numbered(const char* head, std::size_t k, const char* tail = "") {
  std::string out(head);
  out += std::to_string(k);
  out += tail;
  return out;
}

std::string Prefix(std::size_t robot) { return robot == 0 ? std::string() : Numbered("r", robot, "_"); }

// The reference's path over the run, or empty when it cannot be built from the scenario (a
// reference type this build does not know, parameters it refuses).
std::vector<Eigen::Vector2d> SampleReferencePath(const json& scenario) {
  std::vector<Eigen::Vector2d> path;
  try {
    const json& spec = scenario.at("reference");
    const auto* entry = References().Find(spec.at("type").get<std::string>());
    if (!entry) return path;
    std::unique_ptr<Reference> reference = entry->make(spec.value("params", json::object()));
    const double duration = scenario.value("duration", 30.0);
    if (!(duration > 0) || !std::isfinite(duration)) return path;
    path.reserve(kReferencePathPoints);
    for (std::size_t i = 0; i < kReferencePathPoints; ++i) {
      const double t = duration * static_cast<double>(i) / static_cast<double>(kReferencePathPoints - 1);
      const Eigen::Vector3d pose = reference->At(t).pose;
      if (std::isfinite(pose.x()) && std::isfinite(pose.y())) path.emplace_back(pose.x(), pose.y());
    }
  } catch (const std::exception&) {
    path.clear();
  }
  return path;
}

double Micro(double value) { return std::isfinite(value) ? std::round(value * 1e6) / 1e6 : value; }

double Number(const json& object, const char* key, double fallback) {
  auto it = object.find(key);
  return it != object.end() && it->is_number() ? it->get<double>() : fallback;
}

}  // namespace

SceneColor ColorFromHex(const char* hex, double alpha) {
  const long value = std::strtol(hex + 1, nullptr, 16);
  auto part = [&](int shift) { return static_cast<double>((value >> shift) & 0xff) / 255.0; };
  return {part(16), part(8), part(0), alpha};
}

ScenePlan MakeScenePlan(const json& scenario, const std::vector<std::string>& names) {
  ScenePlan plan;
  const auto has = [&](const std::string& name) { return Index(names, name) >= 0; };
  for (std::size_t k = 0;; ++k) {
    const std::string p = Prefix(k);
    if (!has(p + "x") || !has(p + "y")) break;
    ScenePlan::Robot robot{Index(names, p + "x"), Index(names, p + "y"), Index(names, p + "theta"),
                           Numbered("robot_", k),
                           ColorFromHex(k == 0 ? kLeadColor : kFollowerColors[(k - 1) % std::size(kFollowerColors)])};
    plan.robots.push_back(robot);
    plan.trails.push_back({"trail/" + robot.frame, robot.x, robot.y, -1, robot.color, 0.01});
  }
  const json plant = scenario.is_object() ? scenario.value("plant", json::object()) : json::object();
  const json params = plant.is_object() ? plant.value("params", json::object()) : json::object();
  const std::string plant_type = plant.is_object() ? plant.value("type", "") : "";
  if (plant_type == "group") {
    try {
      plan.links = ReadFormationLinks(params);
    } catch (const std::exception&) {
      plan.links.clear();
    }
    if (plan.links.size() != plan.robots.size()) plan.links.clear();
  }
  if (plant_type == "wmm" && params.is_object()) plan.wall_x = Number(params, "wall_x", 2.0);

  plan.reference_path = SampleReferencePath(scenario);
  if (plan.reference_path.empty() && has("x_ref") && has("y_ref"))
    plan.trails.push_back({"trail/reference", Index(names, "x_ref"), Index(names, "y_ref"), -1, ColorFromHex(kReferenceColor), 0.006});
  if (has("x_ref") && has("y_ref"))
    plan.markers.push_back({"reference_pose", Index(names, "x_ref"), Index(names, "y_ref"), -1, Index(names, "theta_ref"),
                            ColorFromHex(kGhostColor, 0.6)});
  if (has("x_hat") && has("y_hat")) {
    plan.trails.push_back({"trail/estimated_pose", Index(names, "x_hat"), Index(names, "y_hat"), -1, ColorFromHex(kEstimateColor), 0.006});
    plan.markers.push_back({"estimated_pose", Index(names, "x_hat"), Index(names, "y_hat"), -1, Index(names, "theta_hat"),
                            ColorFromHex(kEstimateColor, 0.7)});
  }
  if (has("look_ahead_x") && has("look_ahead_y")) {
    plan.trails.push_back({"trail/look_ahead", Index(names, "look_ahead_x"), Index(names, "look_ahead_y"), -1,
                           ColorFromHex(kLookAheadColor), 0.004});
    plan.markers.push_back({"look_ahead", Index(names, "look_ahead_x"), Index(names, "look_ahead_y"), -1, -1, ColorFromHex(kLookAheadColor)});
  }
  if (has("ee_x") && has("ee_y") && has("ee_z")) {
    plan.trails.push_back({"trail/end_effector", Index(names, "ee_x"), Index(names, "ee_y"), Index(names, "ee_z"),
                           ColorFromHex(kEndEffectorColor), 0.006});
    plan.markers.push_back({"end_effector", Index(names, "ee_x"), Index(names, "ee_y"), Index(names, "ee_z"), -1,
                            ColorFromHex(kEndEffectorColor)});
  }
  if (has("ee_x_ref") && has("ee_y_ref") && has("ee_z_ref"))
    plan.trails.push_back({"trail/end_effector_reference", Index(names, "ee_x_ref"), Index(names, "ee_y_ref"),
                           Index(names, "ee_z_ref"), ColorFromHex(kReferenceColor), 0.004});

  if (!plan.reference_path.empty()) {
    double min_x = plan.reference_path[0].x(), max_x = min_x, min_y = plan.reference_path[0].y(), max_y = min_y;
    for (const auto& p : plan.reference_path) {
      min_x = std::min(min_x, p.x()), max_x = std::max(max_x, p.x());
      min_y = std::min(min_y, p.y()), max_y = std::max(max_y, p.y());
    }
    plan.extent_min_y = min_y;
    plan.extent_max_y = max_y;
    // A body about a twentieth of the scene: visible at the zoom that fits the path.
    plan.robot_size = std::clamp(std::max(max_x - min_x, max_y - min_y) / 20.0, 0.03, 0.5);
  }
  return plan;
}

std::uint64_t SimulatedTimeNs(double t) {
  if (!std::isfinite(t) || t <= 0) return 0;
  constexpr double kMaxSeconds = 1.8e10;  // far beyond any scenario's duration; keeps the product in range
  return static_cast<std::uint64_t>(std::llround(std::min(t, kMaxSeconds) * 1e9));
}

json SceneTime(std::uint64_t ns) { return {{"sec", ns / 1000000000u}, {"nsec", ns % 1000000000u}}; }

json ScenePose(double x, double y, double z, double yaw) {
  return {{"position", {{"x", Micro(x)}, {"y", Micro(y)}, {"z", Micro(z)}}},
          {"orientation", {{"x", 0.0}, {"y", 0.0}, {"z", Micro(std::sin(yaw / 2))}, {"w", Micro(std::cos(yaw / 2))}}}};
}

json SceneEntity(std::uint64_t ns, const std::string& frame_id, const std::string& id, bool frame_locked) {
  // Every list present (empty when unused): some readers of JSON scene updates index them
  // without checking.
  return {{"timestamp", SceneTime(ns)},
          {"frame_id", frame_id},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},
          {"frame_locked", frame_locked},
          {"metadata", json::array()},
          {"arrows", json::array()},
          {"cubes", json::array()},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"lines", json::array()},
          {"triangles", json::array()},
          {"texts", json::array()},
          {"models", json::array()}};
}

json SceneColorJson(const SceneColor& color) {
  return {{"r", Micro(color.r)}, {"g", Micro(color.g)}, {"b", Micro(color.b)}, {"a", Micro(color.a)}};
}

json ScenePoint(double x, double y, double z) { return {{"x", Micro(x)}, {"y", Micro(y)}, {"z", Micro(z)}}; }

json SceneLine(json points, const SceneColor& color, double thickness, int type) {
  return {{"type", type},
          {"pose", ScenePose(0, 0, 0, 0)},
          {"thickness", thickness},
          {"scale_invariant", false},
          {"points", std::move(points)},
          {"color", SceneColorJson(color)},
          {"colors", json::array()},
          {"indices", json::array()}};
}

json SceneArrow(double x, double y, double z, double yaw, double length, const SceneColor& color) {
  return {{"pose", ScenePose(x, y, z, yaw)},
          {"shaft_length", 0.7 * length},
          {"shaft_diameter", 0.12 * length},
          {"head_length", 0.3 * length},
          {"head_diameter", 0.3 * length},
          {"color", SceneColorJson(color)}};
}

json SceneSphere(double x, double y, double z, double diameter, const SceneColor& color) {
  return {{"pose", ScenePose(x, y, z, 0)},
          {"size", {{"x", diameter}, {"y", diameter}, {"z", diameter}}},
          {"color", SceneColorJson(color)}};
}

json StaticSceneEntities(const ScenePlan& plan, std::uint64_t ns) {
  json entities = json::array();
  if (!plan.reference_path.empty()) {
    json points = json::array();
    for (const auto& p : plan.reference_path) points.push_back(ScenePoint(p.x(), p.y(), 0));
    json entity = SceneEntity(ns, "world", "reference/path");
    entity["lines"].push_back(SceneLine(std::move(points), ColorFromHex(kReferenceColor), 0.006));
    entities.push_back(std::move(entity));
  }
  const double size = plan.robot_size;
  for (const auto& robot : plan.robots) {
    // In the robot's own frame, locked to it: /robots/tf moves it, no per-sample entity needed.
    json body = SceneEntity(ns, robot.frame, robot.frame + "/body", true);
    body["cylinders"].push_back({{"pose", ScenePose(0, 0, 0.15 * size, 0)},
                                 {"size", {{"x", size}, {"y", size}, {"z", 0.3 * size}}},
                                 {"bottom_scale", 1.0},
                                 {"top_scale", 1.0},
                                 {"color", SceneColorJson(robot.color)}});
    body["arrows"].push_back(SceneArrow(0, 0, 0.35 * size, 0, 0.9 * size, ColorFromHex("#0b2942")));
    entities.push_back(std::move(body));
  }
  if (plan.wall_x) {
    // The plane x = wall_x, drawn as a thin slab over the reference's y range and a bit beyond.
    const double y0 = plan.extent_min_y - 0.3, y1 = plan.extent_max_y + 0.3;
    json wall = SceneEntity(ns, "world", "wall");
    wall["cubes"].push_back({{"pose", ScenePose(*plan.wall_x + 0.01, (y0 + y1) / 2, 0.25, 0)},
                             {"size", {{"x", 0.02}, {"y", y1 - y0}, {"z", 0.5}}},
                             {"color", SceneColorJson(ColorFromHex("#8c564b", 0.35))}});
    entities.push_back(std::move(wall));
  }
  return entities;
}

void AppendExactNumber(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  if (value == 0 && std::signbit(value)) {  // to_chars' "-0" would read back as the integer 0
    out += "-0.0";
    return;
  }
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

void AppendSceneNumber(std::string& out, double value) { AppendExactNumber(out, Micro(value)); }

void AppendSceneTime(std::string& out, std::uint64_t ns) {
  out += "{\"sec\":";
  out += std::to_string(ns / 1000000000u);
  out += ",\"nsec\":";
  out += std::to_string(ns % 1000000000u);
  out += '}';
}

void AppendScenePoint(std::string& out, double x, double y, double z) {
  out += "{\"x\":";
  AppendSceneNumber(out, x);
  out += ",\"y\":";
  AppendSceneNumber(out, y);
  out += ",\"z\":";
  AppendSceneNumber(out, z);
  out += '}';
}

void AppendSceneColor(std::string& out, const SceneColor& color) {
  out += "{\"r\":";
  AppendSceneNumber(out, color.r);
  out += ",\"g\":";
  AppendSceneNumber(out, color.g);
  out += ",\"b\":";
  AppendSceneNumber(out, color.b);
  out += ",\"a\":";
  AppendSceneNumber(out, color.a);
  out += '}';
}

void AppendScenePose(std::string& out, double x, double y, double z, double yaw) {
  out += "{\"position\":";
  AppendScenePoint(out, x, y, z);
  out += ",\"orientation\":{\"x\":0,\"y\":0,\"z\":";
  AppendSceneNumber(out, std::sin(yaw / 2));
  out += ",\"w\":";
  AppendSceneNumber(out, std::cos(yaw / 2));
  out += "}}";
}

void AppendSceneLine(std::string& out, std::string_view points, const SceneColor& color, double thickness, int type) {
  out += "{\"type\":";
  out += std::to_string(type);
  out += ",\"pose\":";
  AppendScenePose(out, 0, 0, 0, 0);
  out += ",\"thickness\":";
  AppendSceneNumber(out, thickness);
  out += ",\"scale_invariant\":false,\"points\":[";
  out += points;
  out += "],\"color\":";
  AppendSceneColor(out, color);
  out += ",\"colors\":[],\"indices\":[]}";
}

void AppendSceneArrow(std::string& out, double x, double y, double z, double yaw, double length, const SceneColor& color) {
  out += "{\"pose\":";
  AppendScenePose(out, x, y, z, yaw);
  out += ",\"shaft_length\":";
  AppendSceneNumber(out, 0.7 * length);
  out += ",\"shaft_diameter\":";
  AppendSceneNumber(out, 0.12 * length);
  out += ",\"head_length\":";
  AppendSceneNumber(out, 0.3 * length);
  out += ",\"head_diameter\":";
  AppendSceneNumber(out, 0.3 * length);
  out += ",\"color\":";
  AppendSceneColor(out, color);
  out += '}';
}

void AppendSceneSphere(std::string& out, double x, double y, double z, double diameter, const SceneColor& color) {
  out += "{\"pose\":";
  AppendScenePose(out, x, y, z, 0);
  out += ",\"size\":";
  AppendScenePoint(out, diameter, diameter, diameter);
  out += ",\"color\":";
  AppendSceneColor(out, color);
  out += '}';
}

void AppendSceneEntity(std::string& out, std::uint64_t ns, std::string_view id, std::string_view arrows,
                       std::string_view spheres, std::string_view lines) {
  out += "{\"timestamp\":";
  AppendSceneTime(out, ns);
  // Our own ids ("trail/robot_0/12", "reference_pose"): plain ASCII, nothing to escape.
  out += ",\"frame_id\":\"world\",\"id\":\"";
  out += id;
  out += "\",\"lifetime\":{\"sec\":0,\"nsec\":0},\"frame_locked\":false,\"metadata\":[],\"arrows\":[";
  out += arrows;
  out += "],\"cubes\":[],\"spheres\":[";
  out += spheres;
  out += "],\"cylinders\":[],\"lines\":[";
  out += lines;
  out += "],\"triangles\":[],\"texts\":[],\"models\":[]}";
}

}  // namespace wmrlab
