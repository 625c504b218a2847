// `sequence`: a reference that changes shape mid-run (paper 004 stresses tracking through a
// change of the reference trajectory). Segments of other reference types run one after another;
// each segment after the first is moved and turned rigidly so that it starts where, and heading
// the way, the previous one ended:
//   T_i = Σ_{k<i} duration_k,  τ = t − T_i (local time of segment i, the last runs on for ever),
//   α_i = θ_end(i−1) − θ_i(0),  p(t) = p_end(i−1) + Rot(α_i) (p_i(τ) − p_i(0)),  θ(t) = θ_i(τ) + α_i,
// with velocity and acceleration turned by Rot(α_i) and v_r, ω_r, v̇_r, ω̇_r unchanged (a rigid
// motion keeps them). Position and heading are continuous at a joint; speed and turn rate jump
// when the segments differ there. Segment 0 is used as given.
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "sim/catalog.h"
#include "sim/parameters.h"
#include "sim/references.h"

namespace wmrlab {

using nlohmann::json;

namespace {

class SequenceReference final : public Reference {
 public:
  explicit SequenceReference(const json& params) {
    double start_time = 0;
    Eigen::Vector3d end_pose = Eigen::Vector3d::Zero();
    const json& segments = params.at("segments");
    for (std::size_t i = 0; i < segments.size(); ++i) {
      const json& spec = segments[i].at("reference");
      Segment segment;
      segment.reference = References().Find(spec.at("type").get<std::string>())->make(spec.at("params"));
      segment.start_time = start_time;
      const Eigen::Vector3d local_start = segment.reference->At(0.0).pose;
      segment.local_start = local_start.head<2>();
      if (i == 0) {
        segment.world_start = local_start.head<2>();
        segment.turn = 0.0;
      } else {
        segment.world_start = end_pose.head<2>();
        segment.turn = end_pose.z() - local_start.z();
      }
      segment.rotation << std::cos(segment.turn), -std::sin(segment.turn), std::sin(segment.turn), std::cos(segment.turn);
      const double duration = segments[i].at("duration").get<double>();
      segments_.push_back(std::move(segment));
      end_pose = Transform(segments_.back(), segments_.back().reference->At(duration)).pose;
      start_time += duration;
    }
  }
  std::string type() const override { return "sequence"; }

  ReferencePoint At(double t) const override {
    std::size_t i = 0;
    while (i + 1 < segments_.size() && t >= segments_[i + 1].start_time) ++i;
    ReferencePoint point = Transform(segments_[i], segments_[i].reference->At(t - segments_[i].start_time));
    point.t = t;
    return point;
  }

 private:
  struct Segment {
    std::unique_ptr<Reference> reference;
    double start_time = 0, turn = 0;
    Eigen::Vector2d local_start, world_start;
    Eigen::Matrix2d rotation;
  };

  static ReferencePoint Transform(const Segment& s, ReferencePoint local) {
    const Eigen::Vector2d position = s.world_start + s.rotation * (local.pose.head<2>() - s.local_start);
    local.pose = {position.x(), position.y(), local.pose.z() + s.turn};
    local.velocity = s.rotation * local.velocity;
    local.acceleration = s.rotation * local.acceleration;
    return local;
  }

  std::vector<Segment> segments_;
};

// Checks the segments array; returns it with every reference resolved.
json ResolveSegments(const json& segments, const std::string& pointer, ValidationIssues& issues) {
  if (!segments.is_array() || segments.empty()) {
    issues.Add(pointer, "must be a non-empty array of {\"duration\": s, \"reference\": {\"type\", \"params\"}}",
               &segments);
    return json::array();
  }
  json resolved = json::array();
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const std::string at = pointer + "/" + std::to_string(i);
    const json& segment = segments[i];
    if (!segment.is_object()) {
      issues.Add(at, "must be an object {\"duration\": s, \"reference\": {...}}", &segment);
      continue;
    }
    for (const auto& [key, value] : segment.items())
      if (key != "duration" && key != "reference")
        issues.Add(at + "/" + PointerToken(key), "is not a known key (known: duration, reference)");
    json out = json::object();
    if (!segment.contains("duration")) {
      issues.Add(at + "/duration", "is required (seconds > 0; the last segment runs on past it)");
    } else if (!segment["duration"].is_number() || !(segment["duration"].get<double>() > 0) ||
               !std::isfinite(segment["duration"].get<double>())) {
      issues.Add(at + "/duration", "must be a finite number > 0 (seconds)", &segment["duration"]);
    } else {
      out["duration"] = segment["duration"];
    }
    if (!segment.contains("reference")) {
      issues.Add(at + "/reference", "is required ({\"type\", \"params\"} of any reference type)");
    } else {
      json reference = References().ResolveSpec(segment["reference"], at + "/reference", issues);
      if (!reference.is_null()) out["reference"] = std::move(reference);
    }
    resolved.push_back(std::move(out));
  }
  return resolved;
}

}  // namespace

ReferenceCatalog::Entry SequenceReferenceEntry() {
  ReferenceCatalog::Entry entry;
  entry.name = "sequence";
  entry.description =
      "A reference that changes shape mid-run (paper 004): segments of other reference types, one after "
      "another, each {\"duration\": s, \"reference\": {\"type\", \"params\"}}. Every segment after the first is "
      "moved and turned rigidly to start where and heading the way the previous one ended (position and "
      "heading continuous; speed and turn rate jump at a joint when the segments differ). The last segment "
      "runs on past its duration.";
  const json default_segments = json::array(
      {{{"duration", 20.0}, {"reference", {{"type", "line"}, {"params", {{"speed", 0.3}}}}}},
       {{"duration", 30.0},
        {"reference", {{"type", "circle"}, {"params", {{"center", {0.0, 1.0}}, {"radius", 1.0}, {"rate", 0.3}, {"phase", -M_PI_2}}}}}}});
  ParameterSpec segments_spec = Object("segments", "the segments, in order: [{\"duration\": s, \"reference\": {\"type\", \"params\"}}, ...]",
                                  default_segments);
  entry.schema = ParameterSchema{segments_spec};
  entry.resolve = [default_segments](const json& params, const std::string& pointer, ValidationIssues& issues) {
    if (!params.is_null() && !params.is_object()) {
      issues.Add(pointer, "must be an object", &params);
      return json::object();
    }
    json resolved = json::object();
    if (params.is_object())
      for (const auto& [key, value] : params.items())
        if (key != "segments") issues.Add(pointer + "/" + PointerToken(key), "is not a known key (known: segments)");
    const json segments = params.is_object() && params.contains("segments") ? params["segments"] : default_segments;
    resolved["segments"] = ResolveSegments(segments, pointer + "/segments", issues);
    return resolved;
  };
  entry.make = [](const json& params) -> std::unique_ptr<Reference> {
    return std::make_unique<SequenceReference>(params);
  };
  return entry;
}

}  // namespace wmrlab
