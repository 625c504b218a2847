#include "server/foxglove/foxglove_channels.h"

#include <cmath>
#include <stdexcept>

#include "server/foxglove/foxglove_schemas.h"

namespace wmrlab {
namespace {

using nlohmann::json;

constexpr const char* kHorizonColor = "#e8710a";


// {"x":..,"y":..,"z":0} and the quaternion of a turn `yaw` about z.
void AppendTranslation(std::string& out, double x, double y) {
  out += "{\"x\":";
  AppendExactNumber(out, x);
  out += ",\"y\":";
  AppendExactNumber(out, y);
  out += ",\"z\":0}";
}
void AppendYaw(std::string& out, double yaw) {
  out += "{\"x\":0,\"y\":0,\"z\":";
  AppendExactNumber(out, std::sin(yaw / 2));
  out += ",\"w\":";
  AppendExactNumber(out, std::cos(yaw / 2));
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

// The open segment of each trail of the plan: its points, its number and when it opened.
struct FoxgloveSampleEncoder::Trails {
  struct Open {
    std::vector<Eigen::Vector3d> points;  // since the last segment closed (its last point first)
    std::size_t segment = 0;
    std::uint64_t opened_ns = 0;
  };
  std::vector<Open> open;
};

FoxgloveSampleEncoder::FoxgloveSampleEncoder(std::shared_ptr<const FoxgloveChannelSet> channels)
    : channels_(std::move(channels)), trails_(std::make_unique<Trails>()) {
  trails_->open.resize(channels_->scene().trails.size());
  for (auto& open : trails_->open) open.points.reserve(64);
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
    AppendSceneTime(text, ns);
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
    AppendSceneTime(text, ns);
    text += ",\"frame_id\":\"world\",\"pose\":{\"position\":";
    AppendTranslation(text, at(robot.x), at(robot.y));
    text += ",\"orientation\":";
    AppendYaw(text, at(robot.theta));
    text += "}}";
    out.push_back({set.pose_channel(k), ns, text});
  }

  // /scene: the trail segments that close at this sample, the markers, formation, horizon.
  text.assign("{\"deletions\":[");
  if (horizon.empty() && had_horizon_) {
    text += "{\"timestamp\":";
    AppendSceneTime(text, ns);
    text += ",\"type\":0,\"id\":\"horizon\"}";
    had_horizon_ = false;
  }
  text += "],\"entities\":[";
  bool first_entity = true;
  const auto next_entity = [&] {
    if (!first_entity) text += ',';
    first_entity = false;
  };
  std::string& items = items_;
  std::string& more = more_;
  for (std::size_t i = 0; i < plan.trails.size(); ++i) {
    const auto& trail = plan.trails[i];
    auto& open = trails_->open[i];
    const Eigen::Vector3d point(at(trail.x), at(trail.y), trail.z < 0 ? 0.0 : at(trail.z));
    if (point.allFinite()) {
      if (open.points.empty()) open.opened_ns = ns;
      open.points.push_back(point);
    }
    if (open.points.size() < 2 || (ns - open.opened_ns < kTrailPeriodNs && open.points.size() < kTrailSegmentPoints)) continue;
    // The segment closes: sent once (lifetime 0, it stays drawn); the next starts at its last point.
    items.clear();
    for (std::size_t p = 0; p < open.points.size(); ++p) {
      if (p) items += ',';
      AppendScenePoint(items, open.points[p].x(), open.points[p].y(), open.points[p].z());
    }
    more.clear();
    AppendSceneLine(more, items, trail.color, trail.thickness);
    next_entity();
    AppendSceneEntity(text, ns, trail.id + "/" + std::to_string(open.segment), "", "", more);
    const Eigen::Vector3d last = open.points.back();
    open.points.clear();
    open.points.push_back(last);
    open.opened_ns = ns;
    ++open.segment;
  }
  const double size = plan.robot_size;
  for (const auto& marker : plan.markers) {
    const double x = at(marker.x), y = at(marker.y), z = marker.z < 0 ? 0.0 : at(marker.z);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
    items.clear();
    next_entity();
    if (marker.theta >= 0 && std::isfinite(at(marker.theta))) {
      AppendSceneArrow(items, x, y, 0.02 * size, at(marker.theta), size, marker.color);
      AppendSceneEntity(text, ns, marker.id, items, "", "");
    } else {
      AppendSceneSphere(items, x, y, z, 0.3 * size, marker.color);
      AppendSceneEntity(text, ns, marker.id, "", items, "");
    }
  }
  if (!plan.links.empty()) {
    items.clear();  // the slots' arrows
    more.clear();   // the links' points
    for (std::size_t k = 1; k < plan.links.size(); ++k) {
      const FormationLink& link = plan.links[k];
      if (link.leader < 0 || static_cast<std::size_t>(link.leader) >= plan.robots.size()) continue;
      const auto& leader = plan.robots[static_cast<std::size_t>(link.leader)];
      const auto& follower = plan.robots[k];
      if (!pose_finite(leader) || !pose_finite(follower)) continue;
      if (!more.empty()) more += ',';
      AppendScenePoint(more, at(leader.x), at(leader.y), 0.01);
      more += ',';
      AppendScenePoint(more, at(follower.x), at(follower.y), 0.01);
      const Eigen::Vector3d slot = FormationSlot(Eigen::Vector3d(at(leader.x), at(leader.y), at(leader.theta)), link);
      SceneColor ghost = follower.color;
      ghost.a = 0.45;
      if (!items.empty()) items += ',';
      AppendSceneArrow(items, slot.x(), slot.y(), 0.02 * size, slot.z(), size, ghost);
    }
    std::string lines;
    if (!more.empty()) AppendSceneLine(lines, more, ColorFromHex("#7f7f7f", 0.8), 0.004, 2);
    next_entity();
    AppendSceneEntity(text, ns, "formation", items, "", lines);
  }
  if (!horizon.empty()) {
    const SceneColor color = ColorFromHex(kHorizonColor);
    items.clear();  // spheres
    more.clear();   // points
    for (const auto& p : horizon) {
      if (!p.allFinite()) continue;
      if (!more.empty()) {
        more += ',';
        items += ',';
      }
      AppendScenePoint(more, p.x(), p.y(), 0.02);
      AppendSceneSphere(items, p.x(), p.y(), 0.02, 0.12 * size, color);
    }
    std::string lines;
    AppendSceneLine(lines, more, color, 0.005);
    next_entity();
    AppendSceneEntity(text, ns, "horizon", "", items, lines);
    had_horizon_ = true;
  }
  text += "]}";
  out.push_back({set.scene_channel(), ns, text});

  // /state: keys in layout order.
  text.assign("{");
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) text += ',';
    text += state_keys_[i];
    AppendExactNumber(text, values[i]);
  }
  text += '}';
  out.push_back({set.state_channel(), ns, text});
}

}  // namespace wmrlab
