// The references that travel a path of lines and arcs: LineArcPath itself, rectangle, waypoints.
#include <algorithm>
#include <cmath>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "sim/parameters.h"
#include "sim/reference_families.h"
#include "sim/references.h"

namespace wmrlab {

using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// LineArcPath

LineArcPath::LineArcPath(const Eigen::Vector2d& start, double start_heading)
    : end_(start), start_heading_(start_heading), end_heading_(start_heading) {}

void LineArcPath::AddLine(double length) { Append(length, 0.0); }

void LineArcPath::AddArc(double radius, double angle) {
  const double curvature = angle >= 0 ? 1.0 / radius : -1.0 / radius;
  Append(std::fabs(angle) * radius, curvature);
}

void LineArcPath::Append(double length, double curvature) {
  if (!(length > 0)) return;  // zero-length pieces add nothing and would break the search
  Segment segment;
  segment.s0 = length_;
  segment.length = length;
  segment.start = end_;
  segment.heading = end_heading_;
  segment.curvature = curvature;
  segments_.push_back(segment);
  length_ += length;
  // The next segment starts where this one ends.
  const Point end = At(length_);
  end_ = end.position;
  end_heading_ = end.heading;
}

LineArcPath::Point LineArcPath::At(double s) const {
  Point point;
  if (segments_.empty()) {
    point.position = end_;
    point.heading = end_heading_;
    return point;
  }
  s = std::clamp(s, 0.0, length_);
  // The last segment whose start is at or before s.
  auto it = std::upper_bound(segments_.begin(), segments_.end(), s,
                             [](double value, const Segment& segment) { return value < segment.s0; });
  const Segment& segment = *(it == segments_.begin() ? it : std::prev(it));
  const double along = std::min(s - segment.s0, segment.length);
  point.curvature = segment.curvature;
  point.heading = segment.heading + segment.curvature * along;
  if (segment.curvature == 0.0) {
    point.position = segment.start + along * Eigen::Vector2d(std::cos(segment.heading), std::sin(segment.heading));
  } else {
    point.position =
        segment.start + (1.0 / segment.curvature) * Eigen::Vector2d(std::sin(point.heading) - std::sin(segment.heading),
                                                                    std::cos(segment.heading) - std::cos(point.heading));
  }
  return point;
}

ReferencePoint PathReferencePoint(double t, const LineArcPath& path, double s, double speed, double heading_offset) {
  const LineArcPath::Point p = path.At(s);
  ReferencePoint point;
  point.t = t;
  const double heading = p.heading + heading_offset;
  point.pose = {p.position.x(), p.position.y(), heading};
  const Eigen::Vector2d direction(std::cos(heading), std::sin(heading));
  const Eigen::Vector2d normal(-direction.y(), direction.x());
  point.v = speed;
  point.omega = speed * p.curvature;
  point.velocity = speed * direction;
  point.acceleration = speed * speed * p.curvature * normal;
  return point;
}

namespace {

// ---------------------------------------------------------------------------------------------
// rectangle: one lap of lines and quarter circles, repeated; the heading grows by ±2π per lap.

LineArcPath RectangleLap(const json& params) {
  const Eigen::Vector2d center = ReadPoint(params["center"]);
  const double width = params["width"].get<double>(), height = params["height"].get<double>();
  const double radius = params["corner_radius"].get<double>();
  const bool clockwise = params["clockwise"].get<bool>();
  const double turn = clockwise ? -M_PI_2 : M_PI_2;
  // Start at the middle of the bottom side, heading along it in the direction of travel.
  LineArcPath lap(center - Eigen::Vector2d(0.0, 0.5 * height), clockwise ? M_PI : 0.0);
  const double straight_x = width - 2.0 * radius, straight_y = height - 2.0 * radius;
  lap.AddLine(0.5 * straight_x);
  lap.AddArc(radius, turn);
  lap.AddLine(straight_y);
  lap.AddArc(radius, turn);
  lap.AddLine(straight_x);
  lap.AddArc(radius, turn);
  lap.AddLine(straight_y);
  lap.AddArc(radius, turn);
  lap.AddLine(0.5 * straight_x);
  return lap;
}

class RectangleReference final : public Reference {
 public:
  explicit RectangleReference(const json& params)
      : lap_(RectangleLap(params)), speed_(params["speed"].get<double>()),
        lap_turn_(params["clockwise"].get<bool>() ? -2.0 * M_PI : 2.0 * M_PI) {}
  std::string type() const override { return "rectangle"; }

  ReferencePoint At(double t) const override {
    const double travelled = speed_ * std::max(t, 0.0);
    const double laps = std::floor(travelled / lap_.length());
    const double along = travelled - laps * lap_.length();
    return PathReferencePoint(t, lap_, along, speed_, laps * lap_turn_);
  }

 private:
  LineArcPath lap_;
  double speed_;
  double lap_turn_;
};

// ---------------------------------------------------------------------------------------------
// waypoints: straight legs between the points, each interior corner rounded by a circular fillet
// tangent to both legs. The fillet radius is `corner_radius`, reduced where the legs are too short
// for it (each fillet may use at most half of each adjacent leg, so fillets never overlap).

LineArcPath WaypointPath(const json& params) {
  const auto rows = ReadTable(params["points"]);
  const double corner_radius = params["corner_radius"].get<double>();
  std::vector<Eigen::Vector2d> points;
  for (const auto& row : rows) points.emplace_back(row[0], row[1]);
  const std::size_t legs = points.size() - 1;
  std::vector<double> leg_length(legs), leg_heading(legs);
  for (std::size_t i = 0; i < legs; ++i) {
    const Eigen::Vector2d d = points[i + 1] - points[i];
    leg_length[i] = d.norm();
    leg_heading[i] = std::atan2(d.y(), d.x());
  }
  // Corner i joins leg i−1 and leg i (1 ≤ i < legs).
  std::vector<double> turn(points.size(), 0.0), radius(points.size(), 0.0), tangent(points.size(), 0.0);
  for (std::size_t i = 1; i < legs; ++i) {
    turn[i] = WrapAngle(leg_heading[i] - leg_heading[i - 1]);
    const double half_tan = std::tan(0.5 * std::fabs(turn[i]));
    if (half_tan < 1e-12) continue;  // collinear: no fillet needed
    const double room = 0.5 * std::min(leg_length[i - 1], leg_length[i]);
    radius[i] = std::min(corner_radius, room / half_tan);
    tangent[i] = radius[i] * half_tan;
  }
  LineArcPath path(points[0], leg_heading[0]);
  for (std::size_t i = 0; i < legs; ++i) {
    path.AddLine(leg_length[i] - tangent[i] - tangent[i + 1]);
    if (i + 1 < legs && radius[i + 1] > 0) path.AddArc(radius[i + 1], turn[i + 1]);
  }
  return path;
}

class WaypointsReference final : public Reference {
 public:
  explicit WaypointsReference(const json& params)
      : path_(WaypointPath(params)), speed_(params["speed"].get<double>()) {}
  std::string type() const override { return "waypoints"; }

  ReferencePoint At(double t) const override {
    const double travelled = speed_ * std::max(t, 0.0);
    if (travelled >= path_.length()) {
      // Arrived: hold the last point, standing, with the last leg's heading.
      const LineArcPath::Point end = path_.At(path_.length());
      ReferencePoint point;
      point.t = t;
      point.pose = {end.position.x(), end.position.y(), end.heading};
      return point;
    }
    return PathReferencePoint(t, path_, travelled, speed_);
  }

 private:
  LineArcPath path_;
  double speed_;
};

}  // namespace

std::unique_ptr<Reference> MakeRectangleReference(const json& params) { return std::make_unique<RectangleReference>(params); }

std::unique_ptr<Reference> MakeWaypointsReference(const json& params) { return std::make_unique<WaypointsReference>(params); }

}  // namespace wmrlab
