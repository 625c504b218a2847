#include "controllers/kanayama_controller.h"

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/models/kanayama_law.h"
#include "controllers/schema_tuned_controller.h"

namespace wmrlab {

namespace {

class KanayamaController final : public SchemaTunedController {
 public:
  KanayamaController(const nlohmann::json& params, const ControllerContext& context)
      : SchemaTunedController(Schema(), params), period_(params.at("period").get<double>()) {
    (void)context;  // a kinematic law: nothing to read from the plant (KanayamaEntry declares which it drives)
    ReadTunables();
  }

  static const ParameterSchema& Schema() {
    static const ParameterSchema schema{
        Tunable(Positive(Real("k1", 1.0, "1/s", "gain on the along-track error x_e"))),
        Tunable(Positive(Real("k2", 4.0, "1/m²", "gain on the cross-track error y_e (times v_r)"))),
        Tunable(Positive(Real("k3", 2.0, "1/s", "gain on the heading error sin θ_e"))),
        AtLeast(Real("period", 0.01, "s", "control period; 0 = every integration step"), 0.0),
        Tunable(AtLeast(Real("max_speed", 0.0, "m/s", "clip |v| to this; 0 = no limit"), 0.0)),
        Tunable(AtLeast(Real("max_turn_rate", 0.0, "rad/s", "clip |ω| to this; 0 = no limit"), 0.0)),
    };
    return schema;
  }

  std::string type() const override { return "kanayama"; }
  double period() const override { return period_; }
  int command_size() const override { return 2; }
  std::vector<ChannelSpec> diagnostic_channels() const override {
    return {{"kanayama_x_e", "m", "along-track error x_e in the robot frame"},
            {"kanayama_y_e", "m", "cross-track error y_e in the robot frame"},
            {"kanayama_theta_e", "rad", "heading error θ_e = wrap(θ_r − θ)"}};
  }

  void Reset(const Observation&, const ReferencePoint&) override {}  // stateless
  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    const Eigen::Vector3d error = TrackingError(in.observation.pose, in.reference.pose);
    Eigen::Vector2d command = KanayamaLaw(error, in.reference.v, in.reference.omega, gains_);
    if (max_speed_ > 0) command[0] = std::clamp(command[0], -max_speed_, max_speed_);
    if (max_turn_rate_ > 0) command[1] = std::clamp(command[1], -max_turn_rate_, max_turn_rate_);
    out.command[0] = command[0];
    out.command[1] = command[1];
    out.diagnostics[0] = error.x();
    out.diagnostics[1] = error.y();
    out.diagnostics[2] = error.z();
  }

 private:
  void ReadTunables() override {
    gains_.k1 = params_.at("k1").get<double>();
    gains_.k2 = params_.at("k2").get<double>();
    gains_.k3 = params_.at("k3").get<double>();
    max_speed_ = params_.at("max_speed").get<double>();
    max_turn_rate_ = params_.at("max_turn_rate").get<double>();
  }

  double period_ = 0.01;
  KanayamaGains gains_;
  double max_speed_ = 0.0;
  double max_turn_rate_ = 0.0;
};

}  // namespace

ControllerCatalog::Entry KanayamaEntry() {
  return ControllerEntry<KanayamaController>(
      "kanayama", {.plants = {"unicycle", "velcmd"}, .commands = {kBodyVelocities}, .measures = {kPoseSignal}},
      "C0: Kanayama's kinematic tracking law v = v_r cos θ_e + k1 x_e, ω = ω_r + k2 v_r y_e + k3 sin θ_e "
      "(Kanayama 1990; paper 000's terminal controller). Commands [v, ω]: drives the unicycle, or is the "
      "outer law of a cascade on the dynamic robot.");
}

}  // namespace wmrlab
