#include "sim/disturbances.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "sim/catalog.h"
#include "sim/noise.h"
#include "sim/parameters.h"

namespace wmrlab {

using nlohmann::json;

namespace {

enum class Target { kTorque, kPoseRate, kSlip, kForce };

constexpr int kMaxChannels = 3;

Target ParseTarget(const std::string& name) {
  if (name == "pose_rate") return Target::kPoseRate;
  if (name == "slip") return Target::kSlip;
  if (name == "force") return Target::kForce;
  return Target::kTorque;
}

int ChannelCount(Target target) { return target == Target::kTorque ? 2 : 3; }

// Where a signal goes: the target field and a weight per channel (0 for untouched channels).
struct Routing {
  Target target = Target::kTorque;
  int channels = 2;
  std::array<double, kMaxChannels> weights{};

  static Routing FromParams(const json& params) {
    Routing routing;
    routing.target = ParseTarget(params["target"].get<std::string>());
    routing.channels = ChannelCount(routing.target);
    const auto weights = ReadRealArray(params["weights"]);
    if (weights.empty()) {
      routing.weights[static_cast<std::size_t>(params["channel"].get<int>())] = 1.0;
    } else {
      for (std::size_t c = 0; c < weights.size(); ++c) routing.weights[c] = weights[c];
    }
    return routing;
  }

  void Add(int channel, double value, PlantDisturbance& out) const {
    switch (target) {
      case Target::kTorque: out.torque[channel] += value; break;
      case Target::kPoseRate: out.pose_rate[channel] += value; break;
      case Target::kSlip: out.slip[channel] += value; break;
      case Target::kForce: out.force[channel] += value; break;
    }
  }
};

// A signal that is the same on every channel, scaled by the routing weights.
template <typename Signal>
class RoutedDisturbance final : public Disturbance {
 public:
  RoutedDisturbance(std::string type_name, const json& params)
      : type_(std::move(type_name)), routing_(Routing::FromParams(params)), signal_(params) {}
  std::string type() const override { return type_; }
  void AddTo(double t, PlantDisturbance& out) const override {
    const double value = signal_.Value(t);
    for (int c = 0; c < routing_.channels; ++c) {
      const double weight = routing_.weights[static_cast<std::size_t>(c)];
      if (weight != 0.0) routing_.Add(c, weight * value, out);
    }
  }

 private:
  std::string type_;
  Routing routing_;
  Signal signal_;
};

struct SineSignal {
  explicit SineSignal(const json& p)
      : amplitude(p["amplitude"].get<double>()), frequency(p["frequency"].get<double>()),
        phase(p["phase"].get<double>()), offset(p["offset"].get<double>()) {}
  double Value(double t) const { return offset + amplitude * std::sin(frequency * t + phase); }
  double amplitude, frequency, phase, offset;
};

struct StepSignal {
  explicit StepSignal(const json& p)
      : time(p["time"].get<double>()), before(p["before"].get<double>()), after(p["after"].get<double>()) {}
  double Value(double t) const { return t < time ? before : after; }
  double time, before, after;
};

struct ConstantSignal {
  explicit ConstantSignal(const json& p) : value(p["value"].get<double>()) {}
  double Value(double) const { return value; }
  double value;
};

// Sample-and-hold Gaussian noise, an independent stream per channel.
class GaussianDisturbance final : public Disturbance {
 public:
  GaussianDisturbance(const json& params, std::uint64_t seed, int index)
      : routing_(Routing::FromParams(params)), mean_(params["mean"].get<double>()),
        std_(params["std"].get<double>()), hold_(params["hold"].get<double>()) {
    for (int c = 0; c < kMaxChannels; ++c)
      streams_[static_cast<std::size_t>(c)] = NoiseStream(seed, GaussianDisturbanceStream(index, c));
  }
  std::string type() const override { return "gaussian"; }
  void AddTo(double t, PlantDisturbance& out) const override {
    // Draw k covers [k·hold, (k+1)·hold); times before 0 use draw 0.
    const double slot = std::floor(t / hold_);
    const std::uint64_t draw = slot > 0 ? static_cast<std::uint64_t>(slot) : 0U;
    for (int c = 0; c < routing_.channels; ++c) {
      const double weight = routing_.weights[static_cast<std::size_t>(c)];
      if (weight == 0.0) continue;
      const double value = mean_ + std_ * streams_[static_cast<std::size_t>(c)].Gaussian(draw);
      routing_.Add(c, weight * value, out);
    }
  }

 private:
  Routing routing_;
  double mean_, std_, hold_;
  std::array<NoiseStream, kMaxChannels> streams_;
};

// A seeded random walk, linearly interpolated between knots every `hold` seconds so the signal
// (a slip velocity) is continuous: w_0 = start, w_k = clamp(w_{k−1} + intensity · √hold · N_k,
// ±limit) (limit 0 = unbounded), N_k = NoiseStream(seed, GaussianDisturbanceStream(index,
// channel)).Gaussian(k). Still a pure function of t: the walk is replayed from knot 0 whenever t
// moves back past the knot last reached (rare: the loop only moves forward, RK4 stages stay
// within one step), and cached otherwise, so a run costs O(1) per call.
class RandomWalkDisturbance final : public Disturbance {
 public:
  RandomWalkDisturbance(const json& params, std::uint64_t seed, int index)
      : routing_(Routing::FromParams(params)), start_(params["start"].get<double>()),
        step_std_(params["intensity"].get<double>() * std::sqrt(params["hold"].get<double>())),
        hold_(params["hold"].get<double>()), limit_(params["limit"].get<double>()) {
    for (int c = 0; c < kMaxChannels; ++c) {
      const auto i = static_cast<std::size_t>(c);
      streams_[i] = NoiseStream(seed, GaussianDisturbanceStream(index, c));
      knot_[i] = 0;
      value_[i] = Clamp(start_);
      next_[i] = Step(c, 0, value_[i]);
    }
  }
  std::string type() const override { return "random-walk"; }
  void AddTo(double t, PlantDisturbance& out) const override {
    const double position = std::max(t, 0.0) / hold_;
    const double slot = std::floor(position);
    const auto knot = static_cast<std::uint64_t>(slot);
    const double fraction = position - slot;
    for (int c = 0; c < routing_.channels; ++c) {
      const double weight = routing_.weights[static_cast<std::size_t>(c)];
      if (weight == 0.0) continue;
      Advance(c, knot);
      const auto i = static_cast<std::size_t>(c);
      routing_.Add(c, weight * (value_[i] + fraction * (next_[i] - value_[i])), out);
    }
  }

 private:
  double Clamp(double value) const { return limit_ > 0 ? std::clamp(value, -limit_, limit_) : value; }
  // w_{k+1} from w_k.
  double Step(int channel, std::uint64_t k, double value) const {
    return Clamp(value + step_std_ * streams_[static_cast<std::size_t>(channel)].Gaussian(k + 1));
  }
  // Moves the cached pair (w_k, w_{k+1}) of `channel` to knot k.
  void Advance(int channel, std::uint64_t knot) const {
    const auto i = static_cast<std::size_t>(channel);
    if (knot < knot_[i]) {
      knot_[i] = 0;
      value_[i] = Clamp(start_);
      next_[i] = Step(channel, 0, value_[i]);
    }
    while (knot_[i] < knot) {
      value_[i] = next_[i];
      ++knot_[i];
      next_[i] = Step(channel, knot_[i], value_[i]);
    }
  }

  Routing routing_;
  double start_, step_std_, hold_, limit_;
  std::array<NoiseStream, kMaxChannels> streams_;
  // The cache: knot index reached and the walk's value there and at the next knot.
  mutable std::array<std::uint64_t, kMaxChannels> knot_{};
  mutable std::array<double, kMaxChannels> value_{}, next_{};
};

class Paper000TorqueDisturbance final : public Disturbance {
 public:
  explicit Paper000TorqueDisturbance(const json& params) : scale_(params["scale"].get<double>()) {}
  std::string type() const override { return "paper000-torque"; }
  void AddTo(double t, PlantDisturbance& out) const override {
    const double s = scale_ * std::sin(t / 20.0);
    out.torque[0] += s;
    out.torque[1] += 2.0 * s;
  }

 private:
  double scale_;
};

// ---------------------------------------------------------------------------------------------
// Registration

std::vector<ParameterSpec> RoutingSpecs() {
  return {
      Choice("target", "torque", {"torque", "pose_rate", "slip", "force"},
             "what is disturbed: wheel torques τ_d [right, left], pose rates [ẋ, ẏ, θ̇], slip [ċ_R, ċ_L, η̇], "
             "or the force on a manipulator's end effector [F_x, F_y, F_z] (N, world frame)"),
      Between(Integer("channel", 0, "which channel of the target gets the signal (0-based) when no weights are given"),
              0, kMaxChannels - 1),
      RealArray("weights", {}, 0, "",
                "per-channel multipliers of the signal (2 for torque, 3 otherwise); replaces `channel`"),
  };
}

ParameterSchema SchemaWith(std::vector<ParameterSpec> specific) {
  std::vector<ParameterSpec> specs = RoutingSpecs();
  for (auto& spec : specific) specs.push_back(std::move(spec));
  return ParameterSchema(std::move(specs));
}

// Schema resolution plus the cross-field rules of the routing parameters.
std::function<json(const json&, const std::string&, ValidationIssues&)> RoutingResolve(ParameterSchema schema) {
  return [schema = std::move(schema)](const json& params, const std::string& pointer, ValidationIssues& issues) {
    json resolved = schema.Resolve(params, pointer, issues);
    if (!resolved.contains("target")) return resolved;
    const int channels = ChannelCount(ParseTarget(resolved["target"].get<std::string>()));
    const std::string target = resolved["target"].get<std::string>();
    if (resolved.contains("channel") && resolved["channel"].get<int>() >= channels)
      issues.Add(pointer + "/channel",
                 "must be < " + std::to_string(channels) + " (target " + target + " has " +
                     std::to_string(channels) + " channels)",
                 &resolved["channel"]);
    if (resolved.contains("weights")) {
      const json& weights = resolved["weights"];
      if (!weights.empty() && weights.size() != static_cast<std::size_t>(channels))
        issues.Add(pointer + "/weights",
                   "must have " + std::to_string(channels) + " elements for target " + target + " (or be empty)",
                   &weights);
      if (!weights.empty() && params.is_object() && params.contains("channel"))
        issues.Add(pointer + "/channel", "must not be given together with weights (weights name every channel)",
                   &params["channel"]);
    }
    return resolved;
  };
}

template <typename Signal>
DisturbanceCatalog::Entry RoutedEntry(std::string name, std::string description, std::vector<ParameterSpec> specific) {
  ParameterSchema schema = SchemaWith(std::move(specific));
  DisturbanceCatalog::Resolve resolve = RoutingResolve(schema);
  return {name, std::move(description), std::move(schema),
          [name](const json& params, std::uint64_t, int) -> std::unique_ptr<Disturbance> {
            return std::make_unique<RoutedDisturbance<Signal>>(name, params);
          },
          std::move(resolve)};
}

}  // namespace

DisturbanceCatalog::Entry SineDisturbanceEntry() {
  return RoutedEntry<SineSignal>("sine", "A sinusoid offset + amplitude · sin(frequency · t + phase) on the chosen target.",
                                 {Real("amplitude", 1.0, "N·m, m/s or rad/s (by target)", "amplitude of the sinusoid"),
                                  Real("frequency", 1.0, "rad/s", "angular frequency"),
                                  Real("phase", 0.0, "rad", "phase at t = 0"),
                                  Real("offset", 0.0, "N·m, m/s or rad/s (by target)", "constant added to the sinusoid")});
}

DisturbanceCatalog::Entry StepDisturbanceEntry() {
  return RoutedEntry<StepSignal>("step", "A step: `before` for t < time, `after` from t = time on.",
                                 {AtLeast(Real("time", 1.0, "s", "time of the step"), 0.0),
                                  Real("before", 0.0, "N·m, m/s or rad/s (by target)", "value before the step"),
                                  Real("after", 1.0, "N·m, m/s or rad/s (by target)", "value from the step on")});
}

DisturbanceCatalog::Entry ConstantDisturbanceEntry() {
  return RoutedEntry<ConstantSignal>("constant", "A constant bias on the chosen target.",
                                     {Real("value", 0.0, "N·m, m/s or rad/s (by target)", "the constant value")});
}

DisturbanceCatalog::Entry GaussianDisturbanceEntry() {
  ParameterSchema schema =
      SchemaWith({Real("mean", 0.0, "N·m, m/s or rad/s (by target)", "mean of the noise"),
                  AtLeast(Real("std", 0.1, "N·m, m/s or rad/s (by target)", "standard deviation"), 0.0),
                  Positive(Real("hold", 0.01, "s", "how long each draw is held (correlation time)"))});
  DisturbanceCatalog::Resolve resolve = RoutingResolve(schema);
  return {"gaussian",
          "Sample-and-hold Gaussian noise mean + std · N(0, 1): a fresh independent draw every `hold` "
          "seconds on each channel, from a counter-based stream of the run's seed and this entry's list "
          "position, so it is a pure function of t and reproducible.",
          std::move(schema), DisturbanceCatalog::Constructor<GaussianDisturbance>(), std::move(resolve)};
}

DisturbanceCatalog::Entry RandomWalkDisturbanceEntry() {
  ParameterSchema schema = SchemaWith(
      {Real("start", 0.0, "N·m, m/s or rad/s (by target)", "value at t = 0"),
       AtLeast(Real("intensity", 0.01, "(by target)/sqrt(s)",
                    "diffusion: the walk's standard deviation grows as intensity · sqrt(t)"),
               0.0),
       Positive(Real("hold", 0.5, "s", "time between knots")),
       AtLeast(Real("limit", 0.0, "N·m, m/s or rad/s (by target)", "the walk is clamped to ±limit; 0 = unbounded"),
               0.0)});
  DisturbanceCatalog::Resolve resolve = RoutingResolve(schema);
  return {"random-walk",
          "A seeded random walk, continuous in time: knots every `hold` seconds, w_k = clamp(w_{k-1} + "
          "intensity · sqrt(hold) · N(0, 1), ±limit) from w_0 = start, linear in between; an independent walk "
          "per channel from the run's seed and this entry's list position, reproducible and a pure function of "
          "t. Paper 004's slowly varying wheel slip (target slip).",
          std::move(schema), DisturbanceCatalog::Constructor<RandomWalkDisturbance>(), std::move(resolve)};
}

DisturbanceCatalog::Entry Paper000TorqueDisturbanceEntry() {
  return {"paper000-torque",
          "Paper 000's wheel torque disturbance τ_d = scale · [sin(t/20), 2 sin(t/20)] N·m on the [right, "
          "left] wheels (Sect. 4).",
          ParameterSchema{Real("scale", 1.0, "", "multiplies the paper's disturbance")},
          [](const json& params, std::uint64_t, int) -> std::unique_ptr<Disturbance> {
            return std::make_unique<Paper000TorqueDisturbance>(params);
          }};
}

}  // namespace wmrlab
