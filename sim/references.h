#pragma once
// The built-in reference trajectories (listed in sim/reference_catalog.cc).
//
// Every reference is valid for all t ≥ 0 and reports, consistently with its pose,
//   ṙ = [ẋ_r, ẏ_r], r̈ = [ẍ_r, ÿ_r], v_r = ‖ṙ‖, θ_r = atan2(ẏ_r, ẋ_r) (unwrapped: continuous in t),
//   ω_r = (ẋ_r ÿ_r − ẏ_r ẍ_r) / v_r²,  v̇_r = ṙ·r̈ / v_r,  ω̇_r = (ẋ_r y⃛_r − ẏ_r x⃛_r) / v_r² − 2 ω_r v̇_r / v_r.
// (`unicycle` and `line` may run backwards or stand still; there θ_r is the vehicle heading, see
// below.) The types, one paragraph each in the catalog description:
//   unicycle      constant v, ω from an initial pose (paper 000's RMPC reference), closed form
//   line          straight line at constant speed
//   circle        centre, radius, signed angular rate, phase (paper 002's circle)
//   sine          x = x0 + v t, y = y0 + A sin(ω t) (paper 000's two-time-scale reference)
//   rectangle     constant speed round a rectangle with circular-arc corners (ω_r jumps at arc ends)
//   figure-eight  lemniscate of Gerono at a constant parameter rate
//   waypoints     straight legs joined by circular fillets, constant speed, holds the last point
//   sequence      segments of the types above one after another, each moved to start where the last
//                 ended (sim/sequence_reference.cc; position and heading continuous)

#include <vector>

#include <Eigen/Core>

#include "sim/catalog.h"
#include "sim/types.h"

namespace wmrlab {

// Builds the reference point of a planar motion from its position and its first three time
// derivatives; `heading` is supplied by the caller so it can be kept continuous (unwrapped).
// Where the speed vanishes, ω_r, v̇_r and ω̇_r are reported as 0.
ReferencePoint PlanarReferencePoint(double t, const Eigen::Vector2d& position, const Eigen::Vector2d& velocity,
                                    const Eigen::Vector2d& acceleration, const Eigen::Vector2d& jerk,
                                    double heading);

// A chain of straight segments and circular arcs, each starting where the previous one ended
// with the same heading (so position and heading are continuous; curvature jumps at the joints).
// Headings accumulate without wrapping.
class LineArcPath {
 public:
  LineArcPath(const Eigen::Vector2d& start, double start_heading);

  void AddLine(double length);
  // Turns by `angle` (signed: > 0 counter-clockwise) on a circle of radius `radius` > 0.
  void AddArc(double radius, double angle);

  double length() const { return length_; }
  double start_heading() const { return start_heading_; }
  double end_heading() const { return end_heading_; }

  struct Point {
    Eigen::Vector2d position;
    double heading = 0;
    double curvature = 0;  // 1/m, > 0 turning left
  };
  // The point at arc length s, clamped to [0, length()]. O(log segments), no allocation.
  Point At(double s) const;

 private:
  struct Segment {
    double s0 = 0;  // arc length at its start
    double length = 0;
    Eigen::Vector2d start;
    double heading = 0;
    double curvature = 0;
  };
  void Append(double length, double curvature);

  Eigen::Vector2d end_;
  double start_heading_ = 0;
  double end_heading_ = 0;
  double length_ = 0;
  std::vector<Segment> segments_;
};

// The reference of a LineArcPath travelled at `speed` from arc length `s` (m): pose, v_r = speed,
// ω_r = speed·κ, v̇_r = ω̇_r = 0 (ω̇_r is a Dirac impulse at each curvature jump and is not reported).
ReferencePoint PathReferencePoint(double t, const LineArcPath& path, double s, double speed,
                                  double heading_offset = 0.0);

// The path references in the reference catalog (sim/reference_catalog.cc), defined in
// sim/references.cc except `sequence` (sim/sequence_reference.cc).
ReferenceCatalog::Entry UnicycleReferenceEntry();
ReferenceCatalog::Entry LineReferenceEntry();
ReferenceCatalog::Entry CircleReferenceEntry();
ReferenceCatalog::Entry SineReferenceEntry();
ReferenceCatalog::Entry RectangleReferenceEntry();
ReferenceCatalog::Entry FigureEightReferenceEntry();
ReferenceCatalog::Entry WaypointsReferenceEntry();
ReferenceCatalog::Entry SequenceReferenceEntry();

}  // namespace wmrlab
