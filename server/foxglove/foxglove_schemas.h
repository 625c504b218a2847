#pragma once
// JSON-Schema texts of the channels in server/foxglove/foxglove_channels.h. The foxglove.* ones
// are our own renderings of Foxglove's public message definitions (github.com/foxglove/schemas,
// the JSON-Schema flavour): same names, fields and units, limited to the fields we send, so
// that Foxglove/Lichtblick recognise the schema by name and any JSON-Schema validator accepts
// our payloads. The state schema is the run's own: one number property per recorded channel,
// its description carrying the unit.

#include <string>
#include <vector>

namespace wmrlab {

inline constexpr const char* kFrameTransformsSchemaName = "foxglove.FrameTransforms";
inline constexpr const char* kPoseInFrameSchemaName = "foxglove.PoseInFrame";
inline constexpr const char* kSceneUpdateSchemaName = "foxglove.SceneUpdate";
inline constexpr const char* kStateSchemaName = "wmrlab.State";

std::string FrameTransformsSchema();
std::string PoseInFrameSchema();
std::string SceneUpdateSchema();
// One property per channel: {"type": ["number", "null"], "description": "<name> [<unit>]"}
// (null stands for a non-finite value, which JSON cannot carry); every channel required.
std::string StateSchema(const std::vector<std::string>& names, const std::vector<std::string>& units);

}  // namespace wmrlab
