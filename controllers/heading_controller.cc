#include "controllers/heading_controller.h"

#include <string>
#include <vector>

#include "controllers/schema_tuned_controller.h"
#include "sim/types.h"

namespace wmrlab {

namespace {

class HeadingController final : public SchemaTunedController {
 public:
  HeadingController(const nlohmann::json& params, const ControllerContext&)
      : SchemaTunedController(Schema(), params), period_(params.at("period").get<double>()) {
    ReadTunables();
  }

  static const ParameterSchema& Schema() {
    static const ParameterSchema schema{
        Tunable(Positive(Real("k", 2.0, "1/s", "gain on the heading error wrap(θ_r − θ)"))),
        AtLeast(Real("period", 0.01, "s", "control period; 0 = every integration step"), 0.0),
    };
    return schema;
  }

  std::string type() const override { return "heading"; }
  double period() const override { return period_; }
  int command_size() const override { return 2; }
  std::vector<ChannelSpec> diagnostic_channels() const override {
    return {{"heading_error", "rad", "wrap(θ_r − θ), the error the law turns on"}};
  }

  void Reset(const Observation&, const ReferencePoint&) override {}  // stateless

  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    const double error = WrapAngle(in.reference.pose.z() - in.observation.pose.z());
    out.command[0] = in.reference.v;
    out.command[1] = k_ * error;
    out.diagnostics[0] = error;
  }

 private:
  void ReadTunables() override { k_ = params_.at("k").get<double>(); }

  double period_ = 0.01;
  double k_ = 2.0;
};

}  // namespace

ControllerCatalog::Entry HeadingEntry() {
  return ControllerEntry<HeadingController>(
      "heading", {.plants = {"unicycle", "velcmd"}, .commands = {kBodyVelocities}, .measures = {kPoseSignal}},
      "A proportional heading controller v = v_r, ω = k wrap(θ_r − θ): turns towards the reference's heading at "
      "its speed, without correcting position (the worked example of docs/adding-a-controller.md).");
}

}  // namespace wmrlab
