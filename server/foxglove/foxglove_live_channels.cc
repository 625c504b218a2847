#include "server/foxglove/foxglove_live_channels.h"

namespace wmrlab {

std::unique_ptr<RunChannelSet> MakeRunChannelSet(const nlohmann::json& /*run*/, const std::vector<std::string>& /*channel_names*/,
                                                 const std::vector<std::string>& /*channel_units*/) {
  return nullptr;  // STAND-IN until server/foxglove/foxglove_channels.h is merged
}

}  // namespace wmrlab
