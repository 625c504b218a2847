#pragma once
// What the live Foxglove endpoint needs of a channel set: for one run, the channels to
// advertise (topic relative to the run, schema) and, per recorded sample row, the message
// payload of each channel. The endpoint is written against this interface so that it knows
// nothing of robots or scenes; the channel set itself (topics, schemas, the conversion of a
// sample row) lives in server/foxglove/foxglove_channels.h, shared with the MCAP export, and
// MakeRunChannelSet adapts it. Tests give their own stand-in.

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace wmrlab {

struct LiveChannel {
  std::string topic;  // relative to the run, e.g. "/state"; the endpoint prefixes "/run/<id>"
  std::string schema_name;
  std::string schema;  // JSON Schema text
};

struct LiveMessage {
  std::size_t channel = 0;        // index into RunChannelSet::channels()
  std::uint64_t log_time_ns = 0;  // simulated time: the Message Data frame's timestamp
  std::string payload;            // JSON text
};

class RunChannelSet {
 public:
  virtual ~RunChannelSet() = default;
  virtual const std::vector<LiveChannel>& channels() const = 0;
  // The messages of one sample row (`values` in the layout's order; `horizon` the MPC's predicted
  // poses when the broadcaster's frame has them). `with_static` is true for the first row a
  // connection receives and after each new subscription: the static entities go out then too.
  virtual void Messages(std::span<const double> values, std::span<const Eigen::Vector3d> horizon, bool with_static,
                        std::vector<LiveMessage>& out) = 0;
};

// Builds the channel set of one run from the run as GET /api/runs/{id} shows it (with its
// scenario) and its channel layout. Null: nothing to publish.
using RunChannelSetFactory = std::function<std::unique_ptr<RunChannelSet>(
    const nlohmann::json& run, const std::vector<std::string>& channel_names, const std::vector<std::string>& channel_units)>;

// The channel set of server/foxglove/foxglove_channels.h behind this interface (what `wmrlab
// serve` publishes).
std::unique_ptr<RunChannelSet> MakeRunChannelSet(const nlohmann::json& run, const std::vector<std::string>& channel_names,
                                                 const std::vector<std::string>& channel_units);

}  // namespace wmrlab
