#pragma once
// The Foxglove channel set of one run, shared by the MCAP export (server/foxglove/mcap_export.h)
// and the live Foxglove WebSocket endpoint, and the encoder that turns each recorded sample into
// the messages of those channels. Every channel is `json` encoded with a `jsonschema` schema
// (server/foxglove/foxglove_schemas.h). Topics, in this order:
//
//   /robots/tf        foxglove.FrameTransforms  one message a sample: world -> robot_<i> for every
//                                               robot (robot_0 the lead, robot_<k> the follower
//                                               whose channels are r<k>_x, r<k>_y, r<k>_theta)
//   /robots/<i>/pose  foxglove.PoseInFrame      one topic per robot (a PoseInFrame holds one pose,
//                                               and a panel shows the latest message of a topic,
//                                               so robots sharing one topic would flicker)
//   /scene            foxglove.SceneUpdate      one a sample: the trail segments that close
//                                               then (about every 0.1 s of simulated time, see
//                                               foxglove_scene.h), the reference pose, formation
//                                               links and slots, estimated pose, look-ahead point,
//                                               end effector, the MPC horizon when given
//   /scene/static     foxglove.SceneUpdate      once: reference path, robot bodies (locked to
//                                               their frames), the wall; lifetime 0. A topic of
//                                               its own so that a player seeking in a recording
//                                               (which replays the latest message per topic)
//                                               still has it; a live server sends it again to
//                                               each new subscriber
//   /state            wmrlab.State              one a sample: every recorded channel by name
//
// Log times are nanoseconds of SIMULATED time (t = 0 is 0 ns), the same in every payload's
// timestamp. Numbers are written in their shortest round-trip form, so a /state value parses
// back to the very double the store holds; a non-finite value is null in /state, and a robot
// whose pose is not finite is left out of /robots/tf and /robots/<i>/pose for that sample.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "server/foxglove/foxglove_scene.h"

namespace wmrlab {

struct FoxgloveChannel {
  std::string topic;
  std::string encoding = "json";
  std::string schema_name;
  std::string schema_encoding = "jsonschema";
  std::string schema;  // the JSON Schema text
};

struct FoxgloveMessage {
  std::size_t channel = 0;        // index into FoxgloveChannelSet::channels()
  std::uint64_t log_time_ns = 0;  // simulated time
  std::string payload;            // JSON text
};

class FoxgloveChannelSet {
 public:
  // `scenario`: the run's (validated) scenario JSON, as the store keeps it; `names`/`units`: its
  // channel layout (RunRecord::channels / channel_units, or the simulation's ChannelLayout);
  // units may be empty (all unknown). std::invalid_argument when the layout has no "t".
  FoxgloveChannelSet(const nlohmann::json& scenario, std::vector<std::string> names, std::vector<std::string> units);
  ~FoxgloveChannelSet();

  const std::vector<FoxgloveChannel>& channels() const { return channels_; }
  std::optional<std::size_t> FindTopic(std::string_view topic) const;
  // True for the channels with one message a sample (all but /scene/static).
  bool PerSample(std::size_t channel) const { return channel != static_channel_; }
  std::size_t robot_count() const;
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<std::string>& units() const { return units_; }
  const ScenePlan& scene() const { return *scene_; }

  std::size_t tf_channel() const { return 0; }
  std::size_t pose_channel(std::size_t robot) const { return 1 + robot; }
  std::size_t scene_channel() const { return scene_channel_; }
  std::size_t static_channel() const { return static_channel_; }
  std::size_t state_channel() const { return state_channel_; }
  int time_index() const { return time_index_; }

 private:
  std::vector<std::string> names_;
  std::vector<std::string> units_;
  int time_index_ = 0;
  std::unique_ptr<ScenePlan> scene_;
  std::vector<FoxgloveChannel> channels_;
  std::size_t scene_channel_ = 0, static_channel_ = 0, state_channel_ = 0;
};

// Turns samples into messages. Keeps the open trail segments, so one encoder follows one run's
// samples in order (the live endpoint keeps one a run and fans its messages out to every client).
class FoxgloveSampleEncoder {
 public:
  explicit FoxgloveSampleEncoder(std::shared_ptr<const FoxgloveChannelSet> channels);
  ~FoxgloveSampleEncoder();

  const FoxgloveChannelSet& channel_set() const { return *channels_; }

  // The one /scene/static message, stamped `log_time_ns` (the run's first sample time, or the
  // time a live client subscribes).
  FoxgloveMessage StaticMessage(std::uint64_t log_time_ns) const;

  // Appends the messages of one sample (`values` in layout order, as the store and the
  // Simulation give them) to `out`: /robots/tf, /robots/<i>/pose, /scene, /state. `horizon`: the
  // MPC's predicted poses in world coordinates (Sample::predicted_poses; empty for a stored run,
  // which does not record them). std::invalid_argument when `values` does not match the layout.
  void SampleMessages(std::span<const double> values, std::span<const Eigen::Vector3d> horizon,
                      std::vector<FoxgloveMessage>& out);

 private:
  struct Trails;
  std::shared_ptr<const FoxgloveChannelSet> channels_;
  std::unique_ptr<Trails> trails_;
  std::vector<std::string> state_keys_;  // "\"name\":" for each channel, quoted once
  bool had_horizon_ = false;
  std::string scratch_, items_, more_;  // reused text buffers
};

}  // namespace wmrlab
