#pragma once
// The Plant interface. Parameters are fixed at construction (const); the state vector is owned
// by the simulation loop (MuJoCo's model/data split), so one Plant can serve many runs.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/channel_spec.h"
#include "sim/noise.h"
#include "sim/types.h"

namespace wmrlab {

// Additive white Gaussian noise on what the sensors report, drawn from a counter-based stream
// indexed by the observation number, so runs are reproducible for a seed.
struct SensorNoise {
  double position_std = 0.0;  // m, on x and y
  double heading_std = 0.0;   // rad, on θ
  double velocity_std = 0.0;  // m/s (or rad/s) on each measured velocity
  NoiseStream stream;
  bool active() const { return position_std > 0 || heading_std > 0 || velocity_std > 0; }
};

// What a controller can rely on about a plant: what its input vector is and which signals each
// Observation carries. Controllers declare what they need in the same words (ControllerNeeds,
// controllers/controller_catalog.h); one check compares the two before a controller is built.
struct PlantPorts {
  std::string command;                // one of the kinds below
  std::vector<std::string> measured;  // some of the signals below
};

// The words of PlantPorts. Command kinds:
inline constexpr const char* kBodyVelocities = "body velocities";  // [v, ω] (unicycle; velcmd's references)
inline constexpr const char* kWheelTorques = "wheel torques";      // [τ_R, τ_L] (diffdrive)
inline constexpr const char* kMotorVoltages = "motor voltages";    // [u_R, u_L] armature voltages (diffdrive, motors)
inline constexpr const char* kJointTorques = "joint torques";      // [τ_R, τ_L, τ_1, τ_2] (wmm)
// Signals:
inline constexpr const char* kPoseSignal = "pose";                 // Observation::pose
inline constexpr const char* kVelocitySignal = "velocity";         // Observation::velocity = [v, ω]
inline constexpr const char* kJointStateSignal = "joint state";    // the wmm's q, q̇ in Observation::extra
inline constexpr const char* kEndEffectorSensors = "end-effector sensors";  // the wmm's accelerometer, force
inline constexpr const char* kRobotPosesSignal = "robot poses";    // a group's poses in Observation::extra

// One list per kind of channel a plant records: the state, the input, the tracking errors, the
// tracking reference values, the outputs (each described at its accessor below). Holds names,
// or the units that go with them.
struct PlantChannelLists {
  std::vector<std::string> state, input, tracking_error, tracking_reference, output;
};

class Plant {
 public:
  virtual ~Plant() = default;

  virtual std::string type() const = 0;
  virtual int state_size() const = 0;
  virtual int input_size() const = 0;
  // Channel names for the state and the input, e.g. {"x","y","theta","v","omega"}, {"u0","u1"}.
  virtual const std::vector<std::string>& state_names() const = 0;
  virtual const std::vector<std::string>& input_names() const = 0;
  // The resolved parameters (defaults filled in), as the run stores them; also what model-based
  // controllers read the plant's nominal model from (controllers/models/plant_models.h).
  virtual const nlohmann::json& parameters() const = 0;
  // What the input is and what the sensors report (see PlantPorts); a plant that declares
  // nothing fits only controllers that ask for nothing.
  virtual PlantPorts ports() const { return {}; }

  virtual Eigen::VectorXd InitialState() const = 0;

  // ẋ = f(t, x, u, d). Must not allocate: called four times per RK4 step.
  virtual void Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                          const PlantDisturbance& disturbance, Eigen::VectorXd& dx) const = 0;

  // Clips the command to what the actuators can deliver (in place).
  virtual void SaturateInput(Eigen::VectorXd& u) const { (void)u; }

  // What the sensors report for state x; `index` numbers the observation for the noise stream.
  virtual void Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
                       Observation& out) const = 0;

  // The (lead) robot's true pose [x, y, θ], for tracking errors and the canvas.
  virtual Eigen::Vector3d Pose(const Eigen::VectorXd& x) const { return x.head<3>(); }

  // False once the state has left the region where the model means anything (or is not
  // finite): the loop then ends the run as diverged.
  virtual bool WithinBounds(const Eigen::VectorXd& x) const;

  // Quantities the plant derives from its state that the single-robot channels do not show (a
  // group's formation errors and the distance between its robots). The loop records them as
  // the last channels of a sample and summarises each in the run's metrics under
  // "outputs" (min, max, mean, rms, final; see sim/metrics.h). Outputs must not allocate.
  virtual const std::vector<std::string>& output_names() const {
    static const std::vector<std::string> none;
    return none;
  }
  virtual void Outputs(double t, const Eigen::VectorXd& x, std::span<double> out) const {
    (void)t;
    (void)x;
    (void)out;
  }

  // Tracking errors the plant defines against the reference beyond the planar pose (e.g. a
  // manipulator's end-effector error per direction), then reference values it records with them
  // (e.g. that end effector's reference). The loop records both right after x_e, y_e, theta_e
  // and gives each tracking error the error metrics of x_e ("errors": e_max, mean, s2, ...),
  // accumulated at every integration step. Tracking writes the errors, then the reference
  // values, into `out`; it must not allocate. Defaults: none.
  virtual const std::vector<std::string>& tracking_error_names() const;
  virtual const std::vector<std::string>& tracking_reference_names() const;
  virtual void Tracking(double t, const Eigen::VectorXd& x, const ReferencePoint& reference,
                        std::span<double> out) const {
    (void)t, (void)x, (void)reference, (void)out;
  }

  // The SI unit of each channel named above, list by list in the same order ("1" for a
  // dimensionless value); a list shorter than its names leaves the rest "" (unknown). Read once,
  // when a simulation lays out its channels. Default: all unknown.
  virtual PlantChannelLists channel_units() const { return {}; }

  // Kinetic energy, where the plant has one (tests and diagnostics); NaN otherwise.
  virtual double KineticEnergy(const Eigen::VectorXd& x) const {
    (void)x;
    return std::nan("");
  }
};

// A plant whose channels and resolved parameters are fixed at construction: it declares each
// channel once (a ChannelSpec: name with unit), and this base answers type, sizes, names, units and parameters.
// The concrete plants (sim/unicycle_plant.h, ...) derive from it and keep only their dynamics.
class DeclaredPlant : public Plant {
 public:
  struct Channels {
    std::vector<ChannelSpec> state, input, tracking_error = {}, tracking_reference = {}, output = {};
  };

  std::string type() const final { return type_; }
  int state_size() const final { return static_cast<int>(names_.state.size()); }
  int input_size() const final { return static_cast<int>(names_.input.size()); }
  const std::vector<std::string>& state_names() const final { return names_.state; }
  const std::vector<std::string>& input_names() const final { return names_.input; }
  const std::vector<std::string>& tracking_error_names() const final { return names_.tracking_error; }
  const std::vector<std::string>& tracking_reference_names() const final { return names_.tracking_reference; }
  const std::vector<std::string>& output_names() const final { return names_.output; }
  PlantChannelLists channel_units() const final { return units_; }
  const nlohmann::json& parameters() const final { return resolved_params_; }

 protected:
  DeclaredPlant(std::string type, const Channels& channels, nlohmann::json resolved_params);

 private:
  std::string type_;
  PlantChannelLists names_, units_;
  nlohmann::json resolved_params_;
};

// Shared bound check: every element finite and |position| below `position_bound` metres.
bool StateFiniteAndBounded(const Eigen::VectorXd& x, double position_bound);

// Shared observation of the dynamic robots whose state starts [x, y, θ, v, ω] (diffdrive,
// velcmd): the pose, and [v, ω] when `measure_velocity`, each with its own Gaussian noise drawn
// from five counter slots per sample so the stream does not depend on what is measured.
void ObservePoseAndVelocity(double t, const Eigen::VectorXd& x, bool measure_velocity, const SensorNoise& noise,
                            std::uint64_t index, Observation& out);

}  // namespace wmrlab
