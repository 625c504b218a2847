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
#include "sim/reference_families.h"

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

namespace {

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
  entry.make = MakeUnicycleReference;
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
  entry.make = MakeLineReference;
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
  entry.make = MakeCircleReference;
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
  entry.make = MakeSineReference;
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
  entry.make = MakeRectangleReference;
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
  entry.make = MakeFigureEightReference;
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
  entry.make = MakeWaypointsReference;
  return entry;
}

}  // namespace wmrlab
