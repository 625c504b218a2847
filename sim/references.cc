// Over 500 lines: the seven path references share the line-arc path code, and each entry sits next to its class.
#include "sim/references.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <iterator>
#include <memory>
#include <string>
#include <utility>

#include "sim/catalog.h"
#include "sim/parameters.h"

namespace wmrlab {

using nlohmann::json;

ReferencePoint PlanarReferencePoint(double t, const Eigen::Vector2d& position, const Eigen::Vector2d& velocity,
                                    const Eigen::Vector2d& acceleration, const Eigen::Vector2d& jerk,
                                    double heading) {
  ReferencePoint point;
  point.t = t;
  point.pose = {position.x(), position.y(), heading};
  point.velocity = velocity;
  point.acceleration = acceleration;
  const double speed = velocity.norm();
  point.v = speed;
  // Below this speed the curvature formulas divide by ~0; the references here never get there
  // except where they stand still on purpose.
  constexpr double kStandingSpeed = 1e-12;
  if (speed > kStandingSpeed) {
    const double speed_squared = speed * speed;
    point.dv = velocity.dot(acceleration) / speed;
    point.omega = (velocity.x() * acceleration.y() - velocity.y() * acceleration.x()) / speed_squared;
    const double cross_rate = velocity.x() * jerk.y() - velocity.y() * jerk.x();
    point.domega = cross_rate / speed_squared - 2.0 * point.omega * point.dv / speed;
  }
  return point;
}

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

Eigen::Vector2d ReadPoint(const json& value) {
  const auto values = ReadRealArray(value);
  return {values[0], values[1]};
}

Eigen::Vector3d ReadPose(const json& value) {
  const auto values = ReadRealArray(value);
  return {values[0], values[1], values[2]};
}

// ---------------------------------------------------------------------------------------------
// unicycle: θ = θ0 + ω t, x and y integrated in closed form.

class UnicycleReference final : public Reference {
 public:
  explicit UnicycleReference(const json& params)
      : start_(ReadPose(params["initial_pose"])), v_(params["v"].get<double>()),
        omega_(params["omega"].get<double>()) {}
  std::string type() const override { return "unicycle"; }

  ReferencePoint At(double t) const override {
    const double turned = omega_ * t;
    const double heading = start_.z() + turned;
    // x = x0 + v t [cos θ0 S − sin θ0 C], y = y0 + v t [sin θ0 S + cos θ0 C] with S = sin(a)/a and
    // C = (1 − cos a)/a: the same as (v/ω)(sin θ − sin θ0) but exact as ω → 0 (series below 1e-4).
    double sine_ratio, cosine_ratio;
    if (std::fabs(turned) < 1e-4) {
      const double a2 = turned * turned;
      sine_ratio = 1.0 - a2 / 6.0 + a2 * a2 / 120.0;
      cosine_ratio = turned * (0.5 - a2 / 24.0);
    } else {
      sine_ratio = std::sin(turned) / turned;
      cosine_ratio = (1.0 - std::cos(turned)) / turned;
    }
    const double c0 = std::cos(start_.z()), s0 = std::sin(start_.z());
    const double travelled = v_ * t;
    ReferencePoint point;
    point.t = t;
    point.pose = {start_.x() + travelled * (c0 * sine_ratio - s0 * cosine_ratio),
                  start_.y() + travelled * (s0 * sine_ratio + c0 * cosine_ratio), heading};
    const Eigen::Vector2d direction(std::cos(heading), std::sin(heading));
    point.v = v_;
    point.omega = omega_;
    point.velocity = v_ * direction;
    point.acceleration = v_ * omega_ * Eigen::Vector2d(-direction.y(), direction.x());
    return point;
  }

 private:
  Eigen::Vector3d start_;
  double v_, omega_;
};

// ---------------------------------------------------------------------------------------------
// line

class LineReference final : public Reference {
 public:
  explicit LineReference(const json& params)
      : start_(ReadPoint(params["start"])), heading_(params["heading"].get<double>()),
        speed_(params["speed"].get<double>()) {}
  std::string type() const override { return "line"; }

  ReferencePoint At(double t) const override {
    ReferencePoint point;
    point.t = t;
    const Eigen::Vector2d direction(std::cos(heading_), std::sin(heading_));
    const Eigen::Vector2d position = start_ + speed_ * t * direction;
    point.pose = {position.x(), position.y(), heading_};
    point.v = speed_;
    point.velocity = speed_ * direction;
    return point;
  }

 private:
  Eigen::Vector2d start_;
  double heading_, speed_;
};

// ---------------------------------------------------------------------------------------------
// circle: [c_x + R cos(ω t + φ), c_y + R sin(ω t + φ)], heading ω t + φ ± π/2.

class CircleReference final : public Reference {
 public:
  explicit CircleReference(const json& params)
      : center_(ReadPoint(params["center"])), radius_(params["radius"].get<double>()),
        rate_(params["rate"].get<double>()), phase_(params["phase"].get<double>()) {}
  std::string type() const override { return "circle"; }

  ReferencePoint At(double t) const override {
    const double angle = rate_ * t + phase_;
    const Eigen::Vector2d radial(std::cos(angle), std::sin(angle));
    ReferencePoint point;
    point.t = t;
    const Eigen::Vector2d position = center_ + radius_ * radial;
    point.pose = {position.x(), position.y(), angle + (rate_ > 0 ? M_PI_2 : -M_PI_2)};
    point.v = radius_ * std::fabs(rate_);
    point.omega = rate_;
    point.velocity = radius_ * rate_ * Eigen::Vector2d(-radial.y(), radial.x());
    point.acceleration = -radius_ * rate_ * rate_ * radial;
    return point;
  }

 private:
  Eigen::Vector2d center_;
  double radius_, rate_, phase_;
};

// ---------------------------------------------------------------------------------------------
// sine: x = x0 + v t, y = y0 + A sin(ω t). With v > 0 the heading stays in (−π/2, π/2), so
// atan2 is already continuous.

class SineReference final : public Reference {
 public:
  explicit SineReference(const json& params)
      : origin_(ReadPoint(params["origin"])), speed_(params["speed"].get<double>()),
        amplitude_(params["amplitude"].get<double>()), frequency_(params["frequency"].get<double>()) {}
  std::string type() const override { return "sine"; }

  ReferencePoint At(double t) const override {
    const double phase = frequency_ * t;
    const double s = std::sin(phase), c = std::cos(phase);
    const double w = frequency_;
    const Eigen::Vector2d position(origin_.x() + speed_ * t, origin_.y() + amplitude_ * s);
    const Eigen::Vector2d velocity(speed_, amplitude_ * w * c);
    const Eigen::Vector2d acceleration(0.0, -amplitude_ * w * w * s);
    const Eigen::Vector2d jerk(0.0, -amplitude_ * w * w * w * c);
    return PlanarReferencePoint(t, position, velocity, acceleration, jerk, std::atan2(velocity.y(), velocity.x()));
  }

 private:
  Eigen::Vector2d origin_;
  double speed_, amplitude_, frequency_;
};

// ---------------------------------------------------------------------------------------------
// figure-eight: lemniscate of Gerono x = c_x + a sin φ, y = c_y + (a/2) sin 2φ, φ = 2π t / T.
// It starts at the centre heading π/4 (north-east), runs the right lobe clockwise and the left
// lobe counter-clockwise. Its speed a φ̇ √(cos²φ + cos²2φ) never vanishes (cos φ = 0 forces
// cos 2φ = −1), and its heading stays within ±3π/4 of −π/2 (it never points due north: there
// ẋ = 0 and ẏ = −a φ̇ < 0), so θ = −π/2 + atan2(ẋ, −ẏ) — atan2 of the velocity turned by +π/2 —
// is continuous for all t.

class FigureEightReference final : public Reference {
 public:
  explicit FigureEightReference(const json& params)
      : center_(ReadPoint(params["center"])), size_(params["size"].get<double>()),
        rate_(2.0 * M_PI / params["period"].get<double>()) {}
  std::string type() const override { return "figure-eight"; }

  ReferencePoint At(double t) const override {
    const double phi = rate_ * t;
    const double s1 = std::sin(phi), c1 = std::cos(phi), s2 = std::sin(2.0 * phi), c2 = std::cos(2.0 * phi);
    const double a = size_, w = rate_;
    const Eigen::Vector2d position(center_.x() + a * s1, center_.y() + 0.5 * a * s2);
    const Eigen::Vector2d velocity(a * w * c1, a * w * c2);
    const Eigen::Vector2d acceleration(-a * w * w * s1, -2.0 * a * w * w * s2);
    const Eigen::Vector2d jerk(-a * w * w * w * c1, -4.0 * a * w * w * w * c2);
    const double heading = -M_PI_2 + std::atan2(velocity.x(), -velocity.y());
    return PlanarReferencePoint(t, position, velocity, acceleration, jerk, heading);
  }

 private:
  Eigen::Vector2d center_;
  double size_, rate_;
};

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

// ---------------------------------------------------------------------------------------------
// Registration

using ResolveFunction = std::function<json(const json&, const std::string&, ValidationIssues&)>;

// Resolves with the schema, then runs `check` on the resolved parameters if every key it needs
// survived (a key that failed the schema is already reported; cross-field rules would only repeat it).
ResolveFunction ResolveThen(ParameterSchema schema, std::vector<std::string> needed,
                            std::function<void(const json&, const std::string&, ValidationIssues&)> check) {
  return [schema = std::move(schema), needed = std::move(needed), check = std::move(check)](
             const json& params, const std::string& pointer, ValidationIssues& issues) {
    json resolved = schema.Resolve(params, pointer, issues);
    for (const auto& key : needed)
      if (!resolved.contains(key)) return resolved;
    check(resolved, pointer, issues);
    return resolved;
  };
}

}  // namespace

ReferenceCatalog::Entry UnicycleReferenceEntry() {
  ReferenceCatalog::Entry entry;
  entry.name = "unicycle";
  entry.description =
      "The path of a unicycle driven by constant speed v and turn rate ω from initial_pose (a circle of "
      "radius v/ω, or a line when ω = 0), in closed form. Paper 000's RMPC reference: initial_pose "
      "[0, 0, π/3], v = 0.015 m/s, ω = 0.04 rad/s. With v < 0 it drives backwards and θ_r is the "
      "vehicle's heading (the path direction + π).";
  entry.schema = ParameterSchema{
      RealArray("initial_pose", {0.0, 0.0, M_PI / 3.0}, 3, "m, m, rad", "start pose [x, y, θ]"),
      Real("v", 0.015, "m/s", "constant forward speed v_r"),
      Real("omega", 0.04, "rad/s", "constant turn rate ω_r (counter-clockwise positive)"),
  };
  entry.make = ReferenceCatalog::Constructor<UnicycleReference>();
  return entry;
}

ReferenceCatalog::Entry LineReferenceEntry() {
  ReferenceCatalog::Entry entry;
  entry.name = "line";
  entry.description = "A straight line from `start` along `heading` at constant `speed` (0 = a fixed pose).";
  entry.schema = ParameterSchema{
      RealArray("start", {0.0, 0.0}, 2, "m", "start point [x, y]"),
      Real("heading", 0.0, "rad", "direction of travel from the x axis"),
      AtLeast(Real("speed", 0.2, "m/s", "constant speed along the line"), 0.0),
  };
  entry.make = ReferenceCatalog::Constructor<LineReference>();
  return entry;
}

ReferenceCatalog::Entry CircleReferenceEntry() {
  ReferenceCatalog::Entry entry;
  entry.name = "circle";
  entry.description =
      "A circle [c_x + R cos(ω t + φ), c_y + R sin(ω t + φ)] at constant angular rate ω (> 0 counter-"
      "clockwise). Paper 002's circle [0.5 + cos(0.05 t), 0.5 + sin(0.05 t)] is the default.";
  entry.schema = ParameterSchema{
      RealArray("center", {0.5, 0.5}, 2, "m", "centre [x, y]"),
      Positive(Real("radius", 1.0, "m", "radius R")),
      Real("rate", 0.05, "rad/s", "angular rate ω about the centre, signed (> 0 counter-clockwise), non-zero"),
      Real("phase", 0.0, "rad", "polar angle φ of the start point seen from the centre"),
  };
  entry.resolve = ResolveThen(entry.schema, {"rate"}, [](const json& p, const std::string& pointer, ValidationIssues& issues) {
    if (p["rate"].get<double>() == 0.0)
      issues.Add(pointer + "/rate", "must be non-zero (a circle needs motion to have a heading)", &p["rate"]);
  });
  entry.make = ReferenceCatalog::Constructor<CircleReference>();
  return entry;
}

ReferenceCatalog::Entry SineReferenceEntry() {
  ReferenceCatalog::Entry entry;
  entry.name = "sine";
  entry.description =
      "A sine wave along x: x = x0 + v t, y = y0 + A sin(ω t). Paper 000's two-time-scale reference "
      "x_r = t, y_r = sin(π t / 180) is the default.";
  entry.schema = ParameterSchema{
      RealArray("origin", {0.0, 0.0}, 2, "m", "start point [x0, y0]"),
      Positive(Real("speed", 1.0, "m/s", "constant forward speed v along x")),
      Real("amplitude", 1.0, "m", "amplitude A of the y oscillation"),
      Real("frequency", M_PI / 180.0, "rad/s", "angular frequency ω of the y oscillation"),
  };
  entry.make = ReferenceCatalog::Constructor<SineReference>();
  return entry;
}

ReferenceCatalog::Entry RectangleReferenceEntry() {
  ReferenceCatalog::Entry entry;
  entry.name = "rectangle";
  entry.description =
      "Laps of a rectangle at constant speed, its corners rounded by quarter circles of corner_radius, "
      "starting at the middle of the bottom side. Position and heading are continuous; ω_r jumps "
      "between 0 and ±speed/corner_radius where an arc begins or ends (ω̇_r is reported as 0). Paper "
      "000 Fig. 11 tracks a rectangle (its size is not given).";
  entry.schema = ParameterSchema{
      RealArray("center", {0.0, 0.0}, 2, "m", "centre [x, y]"),
      Positive(Real("width", 2.0, "m", "side length along x")),
      Positive(Real("height", 1.0, "m", "side length along y")),
      Positive(Real("speed", 0.2, "m/s", "constant speed along the path")),
      Positive(Real("corner_radius", 0.2, "m", "radius of the rounded corners, at most half the shorter side")),
      Boolean("clockwise", false, "travel clockwise instead of counter-clockwise"),
  };
  entry.resolve = ResolveThen(entry.schema, {"width", "height", "corner_radius"},
                              [](const json& p, const std::string& pointer, ValidationIssues& issues) {
                                const double limit = 0.5 * std::min(p["width"].get<double>(), p["height"].get<double>());
                                if (p["corner_radius"].get<double>() > limit)
                                  issues.Add(pointer + "/corner_radius",
                                             "must be <= half the shorter side (" + std::to_string(limit) + " m)",
                                             &p["corner_radius"]);
                              });
  entry.make = ReferenceCatalog::Constructor<RectangleReference>();
  return entry;
}

ReferenceCatalog::Entry FigureEightReferenceEntry() {
  ReferenceCatalog::Entry entry;
  entry.name = "figure-eight";
  entry.description =
      "A lemniscate of Gerono x = c_x + a sin φ, y = c_y + (a/2) sin 2φ with φ = 2π t / period: a figure "
      "eight 2a wide and a tall, starting at its centre heading north-east. The speed varies along it "
      "(fastest through the centre).";
  entry.schema = ParameterSchema{
      RealArray("center", {0.0, 0.0}, 2, "m", "centre (crossing point) [x, y]"),
      Positive(Real("size", 1.0, "m", "half-width a: the curve spans [−a, a] in x and [−a/2, a/2] in y")),
      Positive(Real("period", 60.0, "s", "time for one full figure eight")),
  };
  entry.make = ReferenceCatalog::Constructor<FigureEightReference>();
  return entry;
}

ReferenceCatalog::Entry WaypointsReferenceEntry() {
  ReferenceCatalog::Entry entry;
  entry.name = "waypoints";
  entry.description =
      "Straight legs through a list of points at constant speed, each corner rounded by a circular "
      "fillet tangent to both legs (radius corner_radius, reduced where a leg is too short: a fillet "
      "uses at most half of each adjacent leg, so the path passes near, not through, interior points). "
      "ω_r jumps at fillet ends. After the last point it holds that point with v_r = 0 and the last "
      "leg's heading (the speed steps to 0 there).";
  ParameterSpec points_spec = Table("points", "the waypoints [[x, y], ...] in metres, at least two, consecutive points distinct");
  points_spec.unit = "m";
  points_spec.default_value = json::array({json::array({0.0, 0.0}), json::array({2.0, 0.0}), json::array({2.0, 2.0}),
                                      json::array({0.0, 2.0})});
  entry.schema = ParameterSchema{
      points_spec,
      Positive(Real("speed", 0.2, "m/s", "constant speed along the path")),
      Positive(Real("corner_radius", 0.2, "m", "fillet radius at each interior point (upper bound)")),
  };
  entry.resolve = ResolveThen(
      entry.schema, {"points"}, [](const json& p, const std::string& pointer, ValidationIssues& issues) {
        const json& points = p["points"];
        const std::string points_pointer = pointer + "/points";
        if (points.size() < 2) {
          issues.Add(points_pointer, "must hold at least two points", &points);
          return;
        }
        bool shapes_ok = true;
        for (std::size_t i = 0; i < points.size(); ++i) {
          if (points[i].size() != 2) {
            issues.Add(points_pointer + "/" + std::to_string(i), "must be a point [x, y]", &points[i]);
            shapes_ok = false;
          }
        }
        if (!shapes_ok) return;
        std::vector<Eigen::Vector2d> xy;
        for (const auto& row : points) xy.push_back(ReadPoint(row));
        for (std::size_t i = 1; i < xy.size(); ++i) {
          if ((xy[i] - xy[i - 1]).norm() < 1e-9)
            issues.Add(points_pointer + "/" + std::to_string(i), "must differ from the previous point", &points[i]);
        }
        // A full reversal would need a zero-radius fillet, i.e. a jump of the heading.
        constexpr double kMaxTurn = 179.0 * M_PI / 180.0;
        for (std::size_t i = 1; i + 1 < xy.size(); ++i) {
          const Eigen::Vector2d a = xy[i] - xy[i - 1], b = xy[i + 1] - xy[i];
          if (a.norm() < 1e-9 || b.norm() < 1e-9) continue;
          const double turn = WrapAngle(std::atan2(b.y(), b.x()) - std::atan2(a.y(), a.x()));
          if (std::fabs(turn) > kMaxTurn)
            issues.Add(points_pointer + "/" + std::to_string(i),
                       "must not make the path turn back on itself (turn must be < 179 degrees)", &points[i]);
        }
      });
  entry.make = ReferenceCatalog::Constructor<WaypointsReference>();
  return entry;
}

}  // namespace wmrlab
