#pragma once
// The wire format of the Foxglove WebSocket protocol, subprotocol foxglove.websocket.v1
// (docs/spec.md of the public foxglove/ws-protocol repository), as far as this server speaks it:
// the server's JSON messages (serverInfo, status, advertise, unadvertise, parameterValues), its
// binary frames (Message Data, opcode 0x01: uint32 subscription id, uint64 timestamp in ns,
// payload; Time, opcode 0x02: uint64 ns; both little-endian), and the parsing of what a client
// sends (subscribe, unsubscribe, getParameters, setParameters, subscribeParameterUpdates,
// unsubscribeParameterUpdates). Plain functions without sockets: the session
// (server/foxglove/foxglove_session.h) uses them, the tests call them directly.
//
// Client messages are parsed strictly: bad JSON, a missing or mistyped field, an unknown op, an
// id outside uint32, or more than kMaxListEntries entries in one list throw FoxgloveProtocolError
// with a message naming the field, the value and the rule; the session answers it with a status
// message of level error.

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace wmrlab {

inline constexpr const char* kFoxgloveSubprotocol = "foxglove.websocket.v1";
inline constexpr std::uint8_t kFoxgloveMessageDataOpcode = 0x01;
inline constexpr std::uint8_t kFoxgloveTimeOpcode = 0x02;
inline constexpr std::size_t kMaxListEntries = 1000;  // subscriptions, parameter names... per message
inline constexpr std::size_t kMaxClientMessageBytes = 64 * 1024;

enum class FoxgloveStatusLevel { kInfo = 0, kWarning = 1, kError = 2 };

class FoxgloveProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One advertised channel (the spec's advertise entry).
struct FoxgloveChannelInfo {
  std::uint32_t id = 0;
  std::string topic;
  std::string encoding = "json";
  std::string schema_name;
  std::string schema;  // the JSON Schema text
  std::string schema_encoding = "jsonschema";
};

// Server -> client, JSON text.
std::string ServerInfoMessage(const std::vector<std::string>& capabilities, const nlohmann::json& metadata,
                              const std::string& session_id);
std::string StatusMessage(FoxgloveStatusLevel level, const std::string& message);
std::string AdvertiseMessage(const std::vector<FoxgloveChannelInfo>& channels);
std::string UnadvertiseMessage(const std::vector<std::uint32_t>& channel_ids);
// `parameters`: {name: value}; `request_id` echoed when the client gave one.
std::string ParameterValuesMessage(const nlohmann::json& parameters, const std::optional<std::string>& request_id);

// Server -> client, binary.
std::string MessageDataFrame(std::uint32_t subscription_id, std::uint64_t timestamp_ns, std::string_view payload);
std::string TimeFrame(std::uint64_t timestamp_ns);

// Client -> server.
struct FoxgloveSubscribe {
  struct Entry {
    std::uint32_t id = 0;
    std::uint32_t channel_id = 0;
  };
  std::vector<Entry> subscriptions;
};
struct FoxgloveUnsubscribe {
  std::vector<std::uint32_t> subscription_ids;
};
struct FoxgloveGetParameters {
  std::vector<std::string> names;  // empty: all
  std::optional<std::string> request_id;
};
struct FoxgloveSetParameters {
  struct Entry {
    std::string name;
    nlohmann::json value;  // null: the spec's "unset", which this server refuses
  };
  std::vector<Entry> parameters;
  std::optional<std::string> request_id;
};
struct FoxgloveParameterUpdates {
  bool subscribe = true;  // false: unsubscribeParameterUpdates
  std::vector<std::string> names;
};
using FoxgloveClientMessage = std::variant<FoxgloveSubscribe, FoxgloveUnsubscribe, FoxgloveGetParameters,
                                           FoxgloveSetParameters, FoxgloveParameterUpdates>;

// Throws FoxgloveProtocolError (see the header comment).
FoxgloveClientMessage ParseFoxgloveClientMessage(std::string_view text);

}  // namespace wmrlab
