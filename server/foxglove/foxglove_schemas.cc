#include "server/foxglove/foxglove_schemas.h"

#include <nlohmann/json.hpp>

namespace wmrlab {
namespace {

using nlohmann::json;

json Object(json properties, std::string title = "") {
  json required = json::array();
  for (const auto& [key, value] : properties.items()) required.push_back(key);
  json schema = {{"type", "object"}, {"properties", std::move(properties)}, {"required", std::move(required)}};
  if (!title.empty()) schema["title"] = std::move(title);
  return schema;
}

json Number(const std::string& description) { return {{"type", "number"}, {"description", description}}; }

json Time() {
  return Object({{"sec", {{"type", "integer"}, {"minimum", 0}}},
                 {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}},
                "time");
}

json Vector3(const std::string& unit) {
  return Object({{"x", Number("x [" + unit + "]")}, {"y", Number("y [" + unit + "]")}, {"z", Number("z [" + unit + "]")}});
}

json Quaternion() {
  return Object({{"x", Number("x")}, {"y", Number("y")}, {"z", Number("z")}, {"w", Number("w")}},
                "foxglove.Quaternion");
}

json Pose() { return Object({{"position", Vector3("m")}, {"orientation", Quaternion()}}, "foxglove.Pose"); }

json Color() {
  auto unit = [](const char* name) { return json{{"type", "number"}, {"minimum", 0}, {"maximum", 1}, {"description", name}}; };
  return Object({{"r", unit("red")}, {"g", unit("green")}, {"b", unit("blue")}, {"a", unit("alpha")}}, "foxglove.Color");
}

json ArrayOf(json items) { return {{"type", "array"}, {"items", std::move(items)}}; }

json FrameTransform() {
  return Object({{"timestamp", Time()},
                 {"parent_frame_id", {{"type", "string"}}},
                 {"child_frame_id", {{"type", "string"}}},
                 {"translation", Vector3("m")},
                 {"rotation", Quaternion()}},
                "foxglove.FrameTransform");
}

json Arrow() {
  return Object({{"pose", Pose()},
                 {"shaft_length", Number("m")},
                 {"shaft_diameter", Number("m")},
                 {"head_length", Number("m")},
                 {"head_diameter", Number("m")},
                 {"color", Color()}},
                "foxglove.ArrowPrimitive");
}

json Sized(const char* title) { return Object({{"pose", Pose()}, {"size", Vector3("m")}, {"color", Color()}}, title); }

json Cylinder() {
  return Object({{"pose", Pose()},
                 {"size", Vector3("m")},
                 {"bottom_scale", Number("1")},
                 {"top_scale", Number("1")},
                 {"color", Color()}},
                "foxglove.CylinderPrimitive");
}

json Line() {
  return Object({{"type", {{"type", "integer"}, {"enum", {0, 1, 2}}, {"description", "0 line strip, 1 line loop, 2 line list"}}},
                 {"pose", Pose()},
                 {"thickness", Number("m, or px when scale_invariant")},
                 {"scale_invariant", {{"type", "boolean"}}},
                 {"points", ArrayOf(Vector3("m"))},
                 {"color", Color()},
                 {"colors", ArrayOf(Color())},
                 {"indices", ArrayOf({{"type", "integer"}, {"minimum", 0}})}},
                "foxglove.LinePrimitive");
}

json Text() {
  return Object({{"pose", Pose()},
                 {"billboard", {{"type", "boolean"}}},
                 {"font_size", Number("m, or px when scale_invariant")},
                 {"scale_invariant", {{"type", "boolean"}}},
                 {"color", Color()},
                 {"text", {{"type", "string"}}}},
                "foxglove.TextPrimitive");
}

json Entity() {
  json key_value = Object({{"key", {{"type", "string"}}}, {"value", {{"type", "string"}}}}, "foxglove.KeyValuePair");
  return Object({{"timestamp", Time()},
                 {"frame_id", {{"type", "string"}}},
                 {"id", {{"type", "string"}}},
                 {"lifetime", Object({{"sec", {{"type", "integer"}, {"minimum", 0}}},
                                      {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}},
                                     "duration (0 = until replaced or deleted)")},
                 {"frame_locked", {{"type", "boolean"}}},
                 {"metadata", ArrayOf(key_value)},
                 {"arrows", ArrayOf(Arrow())},
                 {"cubes", ArrayOf(Sized("foxglove.CubePrimitive"))},
                 {"spheres", ArrayOf(Sized("foxglove.SpherePrimitive"))},
                 {"cylinders", ArrayOf(Cylinder())},
                 {"lines", ArrayOf(Line())},
                 {"triangles", ArrayOf(json::object())},
                 {"texts", ArrayOf(Text())},
                 {"models", ArrayOf(json::object())}},
                "foxglove.SceneEntity");
}

std::string Document(json schema) {
  schema["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  return schema.dump();
}

}  // namespace

std::string FrameTransformsSchema() {
  return Document(Object({{"transforms", ArrayOf(FrameTransform())}}, kFrameTransformsSchemaName));
}

std::string PoseInFrameSchema() {
  return Document(Object({{"timestamp", Time()}, {"frame_id", {{"type", "string"}}}, {"pose", Pose()}}, kPoseInFrameSchemaName));
}

std::string SceneUpdateSchema() {
  json deletion = Object({{"timestamp", Time()},
                          {"type", {{"type", "integer"}, {"enum", {0, 1}}, {"description", "0 matching id, 1 all"}}},
                          {"id", {{"type", "string"}}}},
                         "foxglove.SceneEntityDeletion");
  return Document(Object({{"deletions", ArrayOf(std::move(deletion))}, {"entities", ArrayOf(Entity())}}, kSceneUpdateSchemaName));
}

std::string StateSchema(const std::vector<std::string>& names, const std::vector<std::string>& units) {
  json properties = json::object();
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string unit = i < units.size() && !units[i].empty() ? units[i] : "unit unknown";
    properties[names[i]] = {{"type", json::array({"number", "null"})}, {"description", names[i] + " [" + unit + "]"}};
  }
  json required = json::array();
  for (const auto& name : names) required.push_back(name);
  return Document({{"title", kStateSchemaName},
                   {"description", "every recorded channel of the run at one sample; null = not finite"},
                   {"type", "object"},
                   {"properties", std::move(properties)},
                   {"required", std::move(required)}});
}

}  // namespace wmrlab
