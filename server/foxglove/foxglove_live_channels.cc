#include "server/foxglove/foxglove_live_channels.h"

#include <stdexcept>

#include "server/foxglove/foxglove_channels.h"

namespace wmrlab {
namespace {

// The MCAP export's channel set and encoder, one encoder per run and connection (it keeps the
// trail blocks of the samples that connection was sent).
class SharedChannelSet : public RunChannelSet {
 public:
  explicit SharedChannelSet(std::shared_ptr<const FoxgloveChannelSet> set) : set_(set), encoder_(set) {
    for (const FoxgloveChannel& channel : set_->channels())
      channels_.push_back({channel.topic, channel.schema_name, channel.schema});
  }
  const std::vector<LiveChannel>& channels() const override { return channels_; }
  void Messages(std::span<const double> values, std::span<const Eigen::Vector3d> horizon, bool with_static,
                std::vector<LiveMessage>& out) override {
    if (values.size() != set_->names().size()) return;  // not this run's layout
    encoded_.clear();
    encoder_.SampleMessages(values, horizon, encoded_);
    if (with_static && !encoded_.empty()) encoded_.push_back(encoder_.StaticMessage(encoded_.front().log_time_ns));
    for (FoxgloveMessage& message : encoded_) out.push_back({message.channel, message.log_time_ns, std::move(message.payload)});
  }

 private:
  std::shared_ptr<const FoxgloveChannelSet> set_;
  FoxgloveSampleEncoder encoder_;
  std::vector<LiveChannel> channels_;
  std::vector<FoxgloveMessage> encoded_;
};

}  // namespace

std::unique_ptr<RunChannelSet> MakeRunChannelSet(const nlohmann::json& run, const std::vector<std::string>& channel_names,
                                                 const std::vector<std::string>& channel_units) {
  const nlohmann::json scenario = run.value("scenario", nlohmann::json::object());
  try {
    return std::make_unique<SharedChannelSet>(
        std::make_shared<const FoxgloveChannelSet>(scenario, channel_names, channel_units));
  } catch (const std::invalid_argument&) {
    return nullptr;  // a layout without "t": nothing to publish
  }
}

}  // namespace wmrlab
