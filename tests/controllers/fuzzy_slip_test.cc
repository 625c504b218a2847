// C7 fuzzy-t1 / fuzzy-it2 (paper 004): the position law inverts h, the switch near e_p1 = 0, the
// adaptive laws, and both presets closing the loop under slip, with the measured ranking.
#include "controllers/fuzzy_slip_controller.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "sim/catalog.h"
#include "sim/diffdrive_plant.h"
#include "tests/controllers/scenario_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::Figures;
using testing::LoadPreset;
using testing::MakeController;
using testing::MakePlant;
using testing::RecordedRun;
using testing::RunScenario;

const json kPlant = {{"type", "diffdrive"}, {"params", json::object()}};

Observation At(const Eigen::Vector3d& pose, const Eigen::Vector2d& nu, double t = 0.0) {
  Observation o;
  o.t = t;
  o.pose = pose;
  o.velocity = nu;
  return o;
}

// One tick; returns the diagnostics by name.
struct Tick {
  ControllerOutput out;
  std::vector<std::string> names;
  double operator[](const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return out.diagnostics[static_cast<Eigen::Index>(i)];
    ADD_FAILURE() << "no diagnostic " << name;
    return std::nan("");
  }
};

Tick TickOnce(Controller& controller, const Observation& observation, const ReferencePoint& reference) {
  Tick tick;
  for (const ChannelSpec& channel : controller.diagnostic_channels()) tick.names.push_back(channel.name);
  tick.out.command = Eigen::VectorXd::Zero(2);
  tick.out.diagnostics = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(tick.names.size()));
  controller.Compute({observation, reference}, tick.out);
  return tick;
}

TEST(FuzzySlip, OuterLawMakesThePositionErrorDecayAtLambdaOneWithZeroWeights) {
  // Outside the band and with zero weights and no integral yet, the wheel-speed command u solves
  // R(θ)ᵀṗ_C + h u = −Λ1 e_p: the position error obeys ė_p = −Λ1 e_p exactly (eq. 9 with u2).
  auto plant = MakePlant(kPlant);
  const DiffDriveModel model = static_cast<const DiffDrivePlant&>(*plant).model();
  for (const char* type : {"fuzzy-t1", "fuzzy-it2"}) {
    auto controller = MakeController({{"type", type}, {"params", {{"lambda_1", 1.5}}}}, *plant);
    const Eigen::Vector3d pose(0.1, -0.2, 0.4);
    ReferencePoint ref;
    ref.pose = {0.6, 0.1, 0.0};
    ref.velocity = {0.25, 0.1};
    controller->Reset(At(pose, Eigen::Vector2d::Zero()), ref);
    const Tick tick = TickOnce(*controller, At(pose, Eigen::Vector2d::Zero()), ref);
    const double w_r = tick["wheel_speed_ref_right"], w_l = tick["wheel_speed_ref_left"];
    const double v = model.r * (w_r + w_l) / 2, omega = model.r * (w_r - w_l) / (2 * model.b);
    const double c = std::cos(pose.z()), s = std::sin(pose.z());
    const Eigen::Vector2d e(c * (ref.pose.x() - pose.x()) + s * (ref.pose.y() - pose.y()),
                            -s * (ref.pose.x() - pose.x()) + c * (ref.pose.y() - pose.y()));
    EXPECT_NEAR(tick["e_p1"], e.x(), 1e-14);
    EXPECT_DOUBLE_EQ(tick["singular_band"], 0.0);
    // ė_p from the unicycle kinematics of the commanded motion.
    const Eigen::Vector2d ref_body(c * ref.velocity.x() + s * ref.velocity.y(), -s * ref.velocity.x() + c * ref.velocity.y());
    const Eigen::Vector2d e_rate(omega * e.y() - v + ref_body.x(), -omega * e.x() + ref_body.y());
    EXPECT_LT((e_rate + 1.5 * e).norm(), 1e-12) << type;
  }
}

TEST(FuzzySlip, InsideTheBandTheLawUsesLambdaAndStaysBounded) {
  // At e_p1 = 0 the paper's h is singular; with the switch the command is finite, equals the
  // law with e_p1 = λ, and a target just behind (forward band) does not make the robot reverse.
  auto plant = MakePlant(kPlant);
  auto controller = MakeController({{"type", "fuzzy-it2"}, {"params", {{"lambda_band", 0.05}}}}, *plant);
  ReferencePoint ref;
  ref.velocity = {0.3, 0.0};
  for (double ahead : {0.0, 1e-9, -0.02, 0.049}) {
    ref.pose = {ahead, 0.01, 0.0};
    controller->Reset(At(Eigen::Vector3d::Zero(), Eigen::Vector2d(0.3, 0)), ref);
    const Tick tick = TickOnce(*controller, At(Eigen::Vector3d::Zero(), Eigen::Vector2d(0.3, 0)), ref);
    EXPECT_DOUBLE_EQ(tick["singular_band"], 1.0) << ahead;
    EXPECT_TRUE(tick.out.command.allFinite());
    EXPECT_GT(tick["v_d"], 0.0) << ahead;  // still driving forwards
    EXPECT_LT(std::fabs(tick["wheel_speed_ref_right"]), 30.0);
  }
  // The symmetric band is the paper's: beyond −λ the law drives backwards towards the target.
  auto paper = MakeController({{"type", "fuzzy-it2"}, {"params", {{"band", "symmetric"}}}}, *plant);
  ref.pose = {-0.2, 0.0, 0.0};
  ref.velocity = {0.0, 0.0};
  paper->Reset(At(Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero()), ref);
  EXPECT_LT(TickOnce(*paper, At(Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero()), ref)["v_d"], 0.0);
}

TEST(FuzzySlip, AdaptiveLawsFollowTheLyapunovGradient) {
  // One tick from zero weights: φ_i ← −h γ ξ_i (hᵀe)_i for the position loop, so the fuzzy output
  // at the next tick (same error) moves against hᵀe; velocity loop: φ_i ← h γ ξ_i (gᵀ e_v)_i.
  auto plant = MakePlant(kPlant);
  auto controller = MakeController({{"type", "fuzzy-t1"}, {"params", {{"leakage", 0.0}}}}, *plant);
  ReferencePoint ref;
  ref.pose = {0.5, 0.2, 0.0};
  const Observation o = At(Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero());
  controller->Reset(o, ref);
  const Tick first = TickOnce(*controller, o, ref);
  EXPECT_DOUBLE_EQ(first["fuzzy_position_right"], 0.0);
  const Tick second = TickOnce(*controller, o, ref);
  // h at e = (0.5, 0.2): row 1 = [(e2/b − 1) r/2, −(e2/b + 1) r/2] = [0, −0.098]; hᵀe = ...
  const double r = 0.098, b = 0.2, e1 = 0.5, e2 = 0.2;
  const double drive_right = (e2 / b - 1) * r / 2 * e1 - e1 * r / (2 * b) * e2;
  const double drive_left = -(e2 / b + 1) * r / 2 * e1 + e1 * r / (2 * b) * e2;
  EXPECT_LT(second["fuzzy_position_right"] * drive_right, 0.0);
  EXPECT_LT(second["fuzzy_position_left"] * drive_left, 0.0);
  EXPECT_GT(second["weight_norm_position_right"], 0.0);
  EXPECT_GT(second["weight_norm_velocity_right"], 0.0);
}

TEST(FuzzySlip, RejectsAPlantWithoutVelocityAndBadParameters) {
  auto blind = MakePlant({{"type", "diffdrive"}, {"params", {{"measure_velocity", false}}}});
  EXPECT_THROW(MakeController({{"type", "fuzzy-t1"}}, *blind), ValidationError);
  ValidationIssues issues;
  Controllers().ResolveSpec({{"type", "fuzzy-it2"},
                             {"params", {{"footprint", 1.5}, {"sets_per_input", 1}, {"true_disturbances", {{{"type", "nope"}}}}}}},
                            "/controller", issues);
  const std::string message = issues.Message();
  for (const char* pointer : {"/controller/params/footprint", "/controller/params/sets_per_input",
                              "/controller/params/true_disturbances/0/type"})
    EXPECT_NE(message.find(pointer), std::string::npos) << pointer << " in " << message;
  ValidationIssues t1;
  Controllers().ResolveSpec({{"type", "fuzzy-t1"}, {"params", {{"footprint", 0.3}}}}, "/controller", t1);
  EXPECT_NE(t1.Message().find("/controller/params/footprint"), std::string::npos) << "type-1 has no footprint";
}

// ---- The presets.

struct PresetFigures {
  double position_rms = 0, position_rms_settled = 0, position_max_settled = 0, position_final = 0;
  double wheel_speed_error_rms = 0;     // rad/s, after 5 s, both wheels
  double smoothness_v = 0, smoothness_omega = 0;  // L² of v̇, ω̇ after 5 s: Σ ẏ² Δt / T
  double peak_slip = 0, final_weight_position = 0, final_weight_velocity = 0;
};

PresetFigures Measure(const std::string& preset, RecordedRun* keep = nullptr) {
  const json scenario = LoadPreset(preset);
  EXPECT_EQ(scenario["controller"]["params"]["true_disturbances"], scenario["disturbances"]);
  RecordedRun run = RunScenario(scenario);
  EXPECT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  PresetFigures f;
  double sum = 0, sum_settled = 0, wheel = 0, dv = 0, dw = 0, span = 0;
  int count = 0, settled = 0;
  for (std::size_t i = 0; i < run.rows.size(); ++i) {
    const double t = run.Value(i, "t");
    const double e = std::hypot(run.Value(i, "x_e"), run.Value(i, "y_e"));
    sum += e * e;
    ++count;
    f.peak_slip = std::max(f.peak_slip, std::fabs(run.Value(i, "slip_left")));
    if (t < 5.0) continue;
    sum_settled += e * e;
    wheel += std::pow(run.Value(i, "wheel_speed_error_right"), 2) + std::pow(run.Value(i, "wheel_speed_error_left"), 2);
    ++settled;
    f.position_max_settled = std::max(f.position_max_settled, e);
    if (i + 1 < run.rows.size()) {
      const double h = run.Value(i + 1, "t") - t;
      dv += std::pow((run.Value(i + 1, "v") - run.Value(i, "v")) / h, 2) * h;
      dw += std::pow((run.Value(i + 1, "omega") - run.Value(i, "omega")) / h, 2) * h;
      span += h;
    }
  }
  f.position_rms = std::sqrt(sum / count);
  f.position_rms_settled = std::sqrt(sum_settled / settled);
  f.position_final = std::hypot(run.Last("x_e"), run.Last("y_e"));
  f.wheel_speed_error_rms = std::sqrt(wheel / (2 * settled));
  f.smoothness_v = dv / span;
  f.smoothness_omega = dw / span;
  f.final_weight_position = run.Last("weight_norm_position_right");
  f.final_weight_velocity = run.Last("weight_norm_velocity_right");
  if (keep) *keep = std::move(run);
  return f;
}

void Print(const char* name, const PresetFigures& f) {
  std::printf("%s: position RMS %.4f m (after 5 s %.4f, max %.4f, final %.4f), wheel-speed error RMS %.4f rad/s, "
              "L2(v') %.5f, L2(w') %.5f, |phi_p| %.3f, |phi_v| %.3f\n",
              name, f.position_rms, f.position_rms_settled, f.position_max_settled, f.position_final,
              f.wheel_speed_error_rms, f.smoothness_v, f.smoothness_omega, f.final_weight_position,
              f.final_weight_velocity);
}

// Each preset runs once for both tests below (0.3-0.5 s each).
struct Measured {
  PresetFigures it2, t1;
  double max_error_after_first_joint = 0;
  double slip_truth_mismatch = 0;  // recorded slip_* against the scenario's disturbances
};

// Largest difference between the recorded slip channels and the scenario's own disturbances
// evaluated at the sample times (the same seed and list positions as the plant's).
double SlipTruthMismatch(const json& scenario, const RecordedRun& run) {
  std::vector<std::unique_ptr<Disturbance>> disturbances;
  for (std::size_t i = 0; i < scenario["disturbances"].size(); ++i) {
    ValidationIssues issues;
    const json spec = Disturbances().ResolveSpec(scenario["disturbances"][i], "/d", issues);
    disturbances.push_back(Disturbances().Find(spec["type"])->make(spec["params"], scenario["seed"].get<std::uint64_t>(),
                                                                   static_cast<int>(i)));
  }
  double worst = 0;
  for (std::size_t row = 0; row < run.rows.size(); row += 37) {
    PlantDisturbance d;
    for (const auto& disturbance : disturbances) disturbance->AddTo(run.Value(row, "t"), d);
    worst = std::max({worst, std::fabs(d.slip[0] - run.Value(row, "slip_right")),
                      std::fabs(d.slip[1] - run.Value(row, "slip_left")),
                      std::fabs(d.slip[2] - run.Value(row, "slip_lateral")),
                      std::fabs(d.torque[1] - run.Value(row, "tau_d_true_left"))});
  }
  return worst;
}
const Measured& BothPresets() {
  static const Measured measured = [] {
    Measured m;
    RecordedRun run;
    m.it2 = Measure("fuzzy-slip", &run);
    m.max_error_after_first_joint = run.MaxPositionError(19.0);
    m.slip_truth_mismatch = SlipTruthMismatch(LoadPreset("fuzzy-slip"), run);
    m.t1 = Measure("fuzzy-slip-t1");
    Print("fuzzy-slip (IT2)", m.it2);
    Print("fuzzy-slip-t1 (T1)", m.t1);
    return m;
  }();
  return measured;
}

TEST(FuzzySlip, BothLoopsCloseOnTheFuzzySlipPresets) {
  const PresetFigures& it2 = BothPresets().it2;
  const PresetFigures& t1 = BothPresets().t1;
  for (const PresetFigures* f : {&it2, &t1}) {
    // Stated bounds (the start is 0.42 m off; slip up to 0.05 m/s per wheel, tau_d up to 2 N m).
    EXPECT_LT(f->position_rms_settled, 0.03);
    EXPECT_LT(f->position_max_settled, 0.08);
    EXPECT_LT(f->position_final, 0.03);
    EXPECT_LT(f->wheel_speed_error_rms, 0.05);  // the inner loop tracks its command
    EXPECT_GT(f->peak_slip, 0.01);              // the slip is really there
    EXPECT_GT(f->final_weight_position, 0.0);   // and the fuzzy systems adapted
    EXPECT_GT(f->final_weight_velocity, 0.0);
  }
  // The reference changes shape at 20 s (line -> circle) and 45 s (circle -> sine); the error
  // stays bounded through both joints.
  EXPECT_LT(BothPresets().max_error_after_first_joint, 0.08);
  // The slip the charts show is the slip the plant felt.
  EXPECT_LT(BothPresets().slip_truth_mismatch, 1e-12);
}

TEST(FuzzySlip, MeasuredRankingOfTypeOneAgainstIntervalTypeTwo) {
  // Paper 004 claims the IT2 controller gives a smaller position error and a smoother velocity
  // than T1. We assert what we measure (see the presets' descriptions), not the claim.
  const PresetFigures& it2 = BothPresets().it2;
  const PresetFigures& t1 = BothPresets().t1;
  const double error_ratio = it2.position_rms_settled / t1.position_rms_settled;
  const double smoothness_ratio = (it2.smoothness_v + it2.smoothness_omega) / (t1.smoothness_v + t1.smoothness_omega);
  std::printf("IT2/T1: settled position RMS ratio %.4f, L2(v') + L2(w') ratio %.4f\n", error_ratio, smoothness_ratio);
  // Measured: IT2/T1 position RMS after 5 s 0.9995 (no meaningful difference), velocity
  // roughness 1.0096 (IT2 about 1 % less smooth). So the paper's ranking is not reproduced: the
  // two are the same to within 1 %, and if anything T1 has the smoother velocity.
  EXPECT_GT(error_ratio, 0.99);
  EXPECT_LT(error_ratio, 1.01);
  EXPECT_GT(smoothness_ratio, 1.0);
  EXPECT_LT(smoothness_ratio, 1.05);
}

}  // namespace
}  // namespace wmrlab
