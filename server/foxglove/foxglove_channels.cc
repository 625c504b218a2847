#include "server/foxglove/foxglove_channels.h"

#include <charconv>
#include <cmath>
#include <stdexcept>

#include "server/foxglove/foxglove_schemas.h"

namespace wmrlab {
namespace {

using nlohmann::json;

constexpr const char* kHorizonColor = "#e8710a";

// Shortest round-trip text of a finite double (what nlohmann-json writes too); null otherwise.
void AppendNumber(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

void AppendTime(std::string& out, std::uint64_t ns) {
  out += "{\"sec\":";
  out += std::to_string(ns / 1000000000u);
  out += ",\"nsec\":";
  out += std::to_string(ns % 1000000000u);
  out += '}';
}

// {"x":..,"y":..,"z":0} and the quaternion of a turn `yaw` about z.
void AppendTranslation(std::string& out, double x, double y) {
  out += "{\"x\":";
  AppendNumber(out, x);
  out += ",\"y\":";
  AppendNumber(out, y);
  out += ",\"z\":0}";
}
void AppendYaw(std::string& out, double yaw) {
  out += "{\"x\":0,\"y\":0,\"z\":";
  AppendNumber(out, std::sin(yaw / 2));
  out += ",\"w\":";
  AppendNumber(out, std::cos(yaw / 2));
  out += '}';
}

}  // namespace

FoxgloveChannelSet::FoxgloveChannelSet(const json& scenario, std::vector<std::string> names, std::vector<std::string> units)
    : names_(std::move(names)), units_(std::move(units)) {
  units_.resize(names_.size());
  time_index_ = -1;
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == "t") time_index_ = static_cast<int>(i);
  if (time_index_ < 0) throw std::invalid_argument("the channel layout has no \"t\" channel");
  scene_ = std::make_unique<ScenePlan>(MakeScenePlan(scenario, names_));

  channels_.push_back({"/robots/tf", "json", kFrameTransformsSchemaName, "jsonschema", FrameTransformsSchema()});
  const std::string pose_schema = PoseInFrameSchema();
  for (std::size_t k = 0; k < scene_->robots.size(); ++k)
    channels_.push_back({"/robots/" + std::to_string(k) + "/pose", "json", kPoseInFrameSchemaName, "jsonschema", pose_schema});
  const std::string scene_schema = SceneUpdateSchema();
  scene_channel_ = channels_.size();
  channels_.push_back({"/scene", "json", kSceneUpdateSchemaName, "jsonschema", scene_schema});
  static_channel_ = channels_.size();
  channels_.push_back({"/scene/static", "json", kSceneUpdateSchemaName, "jsonschema", scene_schema});
  state_channel_ = channels_.size();
  channels_.push_back({"/state", "json", kStateSchemaName, "jsonschema", StateSchema(names_, units_)});
}

FoxgloveChannelSet::~FoxgloveChannelSet() = default;

std::optional<std::size_t> FoxgloveChannelSet::FindTopic(std::string_view topic) const {
  for (std::size_t i = 0; i < channels_.size(); ++i)
    if (channels_[i].topic == topic) return i;
  return std::nullopt;
}

std::size_t FoxgloveChannelSet::robot_count() const { return scene_->robots.size(); }

// The open block of each trail of the plan: its points and its number.
struct FoxgloveSampleEncoder::Trails {
  struct Open {
    std::vector<Eigen::Vector3d> points;
    std::size_t block = 0;
  };
  std::vector<Open> open;
};

FoxgloveSampleEncoder::FoxgloveSampleEncoder(std::shared_ptr<const FoxgloveChannelSet> channels)
    : channels_(std::move(channels)), trails_(std::make_unique<Trails>()) {
  trails_->open.resize(channels_->scene().trails.size());
  for (auto& open : trails_->open) open.points.reserve(kTrailBlockPoints);
  for (const auto& name : channels_->names()) state_keys_.push_back(json(name).dump() + ":");
}

FoxgloveSampleEncoder::~FoxgloveSampleEncoder() = default;

FoxgloveMessage FoxgloveSampleEncoder::StaticMessage(std::uint64_t log_time_ns) const {
  json update = {{"deletions", json::array()}, {"entities", StaticSceneEntities(channels_->scene(), log_time_ns)}};
  return {channels_->static_channel(), log_time_ns, update.dump()};
}

void FoxgloveSampleEncoder::SampleMessages(std::span<const double> values, std::span<const Eigen::Vector3d> horizon,
                                           std::vector<FoxgloveMessage>& out) {
  const FoxgloveChannelSet& set = *channels_;
  const ScenePlan& plan = set.scene();
  if (values.size() != set.names().size())
    throw std::invalid_argument("a sample of " + std::to_string(values.size()) + " values for a layout of " +
                                std::to_string(set.names().size()) + " channels");
  const double t = values[static_cast<std::size_t>(set.time_index())];
  const std::uint64_t ns = SimulatedTimeNs(t);
  const auto at = [&](int index) { return index < 0 ? 0.0 : values[static_cast<std::size_t>(index)]; };
  const auto pose_finite = [&](const ScenePlan::Robot& robot) {
    return std::isfinite(at(robot.x)) && std::isfinite(at(robot.y)) && std::isfinite(at(robot.theta));
  };

  // /robots/tf
  std::string& text = scratch_;
  text.assign("{\"transforms\":[");
  bool first = true;
  for (const auto& robot : plan.robots) {
    if (!pose_finite(robot)) continue;
    if (!first) text += ',';
    first = false;
    text += "{\"timestamp\":";
    AppendTime(text, ns);
    text += ",\"parent_frame_id\":\"world\",\"child_frame_id\":\"";
    text += robot.frame;
    text += "\",\"translation\":";
    AppendTranslation(text, at(robot.x), at(robot.y));
    text += ",\"rotation\":";
    AppendYaw(text, at(robot.theta));
    text += '}';
  }
  text += "]}";
  out.push_back({set.tf_channel(), ns, text});

  // /robots/<i>/pose
  for (std::size_t k = 0; k < plan.robots.size(); ++k) {
    const auto& robot = plan.robots[k];
    if (!pose_finite(robot)) continue;
    text.assign("{\"timestamp\":");
    AppendTime(text, ns);
    text += ",\"frame_id\":\"world\",\"pose\":{\"position\":";
    AppendTranslation(text, at(robot.x), at(robot.y));
    text += ",\"orientation\":";
    AppendYaw(text, at(robot.theta));
    text += "}}";
    out.push_back({set.pose_channel(k), ns, text});
  }

  // /scene
  json entities = json::array();
  json deletions = json::array();
  for (std::size_t i = 0; i < plan.trails.size(); ++i) {
    const auto& trail = plan.trails[i];
    auto& open = trails_->open[i];
    const Eigen::Vector3d point(at(trail.x), at(trail.y), trail.z < 0 ? 0.0 : at(trail.z));
    if (point.allFinite()) {
      if (open.points.size() >= kTrailBlockPoints) {
        // The closed block stays drawn (lifetime 0); the next starts at its last point so they join.
        const Eigen::Vector3d last = open.points.back();
        open.points.clear();
        open.points.push_back(last);
        ++open.block;
      }
      open.points.push_back(point);
    }
    if (open.points.size() < 2) continue;
    json points = json::array();
    for (const auto& p : open.points) points.push_back(ScenePoint(p.x(), p.y(), p.z()));
    json entity = SceneEntity(ns, "world", trail.id + "/" + std::to_string(open.block));
    entity["lines"].push_back(SceneLine(std::move(points), trail.color, trail.thickness));
    entities.push_back(std::move(entity));
  }
  const double size = plan.robot_size;
  for (const auto& marker : plan.markers) {
    const double x = at(marker.x), y = at(marker.y), z = marker.z < 0 ? 0.0 : at(marker.z);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
    json entity = SceneEntity(ns, "world", marker.id);
    if (marker.theta >= 0 && std::isfinite(at(marker.theta)))
      entity["arrows"].push_back(SceneArrow(x, y, 0.02 * size, at(marker.theta), size, marker.color));
    else
      entity["spheres"].push_back(SceneSphere(x, y, z, 0.3 * size, marker.color));
    entities.push_back(std::move(entity));
  }
  if (!plan.links.empty()) {
    json formation = SceneEntity(ns, "world", "formation");
    json points = json::array();
    for (std::size_t k = 1; k < plan.links.size(); ++k) {
      const FormationLink& link = plan.links[k];
      if (link.leader < 0 || static_cast<std::size_t>(link.leader) >= plan.robots.size()) continue;
      const auto& leader = plan.robots[static_cast<std::size_t>(link.leader)];
      const auto& follower = plan.robots[k];
      if (!pose_finite(leader) || !pose_finite(follower)) continue;
      points.push_back(ScenePoint(at(leader.x), at(leader.y), 0.01));
      points.push_back(ScenePoint(at(follower.x), at(follower.y), 0.01));
      const Eigen::Vector3d slot = FormationSlot(Eigen::Vector3d(at(leader.x), at(leader.y), at(leader.theta)), link);
      SceneColor ghost = follower.color;
      ghost.a = 0.45;
      formation["arrows"].push_back(SceneArrow(slot.x(), slot.y(), 0.02 * size, slot.z(), size, ghost));
    }
    if (!points.empty()) formation["lines"].push_back(SceneLine(std::move(points), ColorFromHex("#7f7f7f", 0.8), 0.004, 2));
    entities.push_back(std::move(formation));
  }
  if (!horizon.empty()) {
    json points = json::array();
    json entity = SceneEntity(ns, "world", "horizon");
    const SceneColor color = ColorFromHex(kHorizonColor);
    for (const auto& p : horizon) {
      if (!p.allFinite()) continue;
      points.push_back(ScenePoint(p.x(), p.y(), 0.02));
      entity["spheres"].push_back(SceneSphere(p.x(), p.y(), 0.02, 0.12 * size, color));
    }
    entity["lines"].push_back(SceneLine(std::move(points), color, 0.005));
    entities.push_back(std::move(entity));
    had_horizon_ = true;
  } else if (had_horizon_) {
    deletions.push_back({{"timestamp", SceneTime(ns)}, {"type", 0}, {"id", "horizon"}});
    had_horizon_ = false;
  }
  json update = {{"deletions", std::move(deletions)}, {"entities", std::move(entities)}};
  out.push_back({set.scene_channel(), ns, update.dump()});

  // /state: keys in layout order.
  text.assign("{");
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) text += ',';
    text += state_keys_[i];
    AppendNumber(text, values[i]);
  }
  text += '}';
  out.push_back({set.state_channel(), ns, text});
}

}  // namespace wmrlab
