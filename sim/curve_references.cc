// The closed-form reference curves: unicycle, line, circle, sine, figure-eight (sim/reference_families.h).
#include <cmath>
#include <memory>
#include <string>

#include "sim/parameters.h"
#include "sim/reference_families.h"
#include "sim/references.h"

namespace wmrlab {

using nlohmann::json;

Eigen::Vector2d ReadPoint(const json& value) {
  const auto values = ReadRealArray(value);
  return {values[0], values[1]};
}

Eigen::Vector3d ReadPose(const json& value) {
  const auto values = ReadRealArray(value);
  return {values[0], values[1], values[2]};
}

namespace {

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

}  // namespace

std::unique_ptr<Reference> MakeUnicycleReference(const json& params) { return std::make_unique<UnicycleReference>(params); }

std::unique_ptr<Reference> MakeLineReference(const json& params) { return std::make_unique<LineReference>(params); }

std::unique_ptr<Reference> MakeCircleReference(const json& params) { return std::make_unique<CircleReference>(params); }

std::unique_ptr<Reference> MakeSineReference(const json& params) { return std::make_unique<SineReference>(params); }

std::unique_ptr<Reference> MakeFigureEightReference(const json& params) { return std::make_unique<FigureEightReference>(params); }

}  // namespace wmrlab
