#include "server/foxglove/foxglove_protocol.h"

#include <limits>

#include "server/common/json_response.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

void AppendLittleEndian(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xffu));
}

[[noreturn]] void Refuse(const std::string& message) { throw FoxgloveProtocolError(message); }

std::string Shown(const json& value) {
  std::string text = SafeDump(value);
  if (text.size() > 80) text = text.substr(0, 77) + "...";
  return text;
}

const json& Field(const json& message, const std::string& op, const char* name) {
  auto it = message.find(name);
  if (it == message.end()) Refuse(op + ": the field \"" + name + "\" is missing");
  return *it;
}

const json& ListField(const json& message, const std::string& op, const char* name) {
  const json& list = Field(message, op, name);
  if (!list.is_array()) Refuse(op + ": \"" + name + "\" must be an array, got " + Shown(list));
  if (list.size() > kMaxListEntries)
    Refuse(op + ": \"" + name + "\" has " + std::to_string(list.size()) + " entries, at most " +
           std::to_string(kMaxListEntries) + " are taken per message");
  return list;
}

std::uint32_t Uint32(const json& value, const std::string& what) {
  const auto refuse = [&] { Refuse(what + " must be an integer from 0 to 4294967295, got " + Shown(value)); };
  if (!value.is_number_integer()) refuse();
  if (!value.is_number_unsigned() && value.get<std::int64_t>() < 0) refuse();
  const std::uint64_t number = value.get<std::uint64_t>();
  if (number > std::numeric_limits<std::uint32_t>::max()) refuse();
  return static_cast<std::uint32_t>(number);
}

std::vector<std::string> Names(const json& list, const std::string& what) {
  std::vector<std::string> names;
  names.reserve(list.size());
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (!list[i].is_string()) Refuse(what + "[" + std::to_string(i) + "] must be a string, got " + Shown(list[i]));
    names.push_back(list[i].get<std::string>());
  }
  return names;
}

// The spec's optional request id: a string.
std::optional<std::string> RequestId(const json& message, const std::string& op) {
  auto it = message.find("id");
  if (it == message.end() || it->is_null()) return std::nullopt;
  if (!it->is_string()) Refuse(op + ": \"id\" must be a string, got " + Shown(*it));
  return it->get<std::string>();
}

}  // namespace

std::string ServerInfoMessage(const std::vector<std::string>& capabilities, const json& metadata,
                              const std::string& session_id) {
  return SafeDump(json{{"op", "serverInfo"},
                       {"name", "wmrlab"},
                       {"capabilities", capabilities},
                       {"supportedEncodings", json::array({"json"})},
                       {"metadata", metadata},
                       {"sessionId", session_id}});
}

std::string StatusMessage(FoxgloveStatusLevel level, const std::string& message) {
  return SafeDump(json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}});
}

std::string AdvertiseMessage(const std::vector<FoxgloveChannelInfo>& channels) {
  json list = json::array();
  for (const FoxgloveChannelInfo& channel : channels)
    list.push_back({{"id", channel.id},
                    {"topic", channel.topic},
                    {"encoding", channel.encoding},
                    {"schemaName", channel.schema_name},
                    {"schema", channel.schema},
                    {"schemaEncoding", channel.schema_encoding}});
  return SafeDump(json{{"op", "advertise"}, {"channels", std::move(list)}});
}

std::string UnadvertiseMessage(const std::vector<std::uint32_t>& channel_ids) {
  return SafeDump(json{{"op", "unadvertise"}, {"channelIds", channel_ids}});
}

std::string ParameterValuesMessage(const json& parameters, const std::optional<std::string>& request_id) {
  json list = json::array();
  for (const auto& [name, value] : parameters.items()) list.push_back({{"name", name}, {"value", value}});
  json message = {{"op", "parameterValues"}, {"parameters", std::move(list)}};
  if (request_id) message["id"] = *request_id;
  return SafeDump(message);
}

std::string MessageDataFrame(std::uint32_t subscription_id, std::uint64_t timestamp_ns, std::string_view payload) {
  std::string frame;
  frame.reserve(13 + payload.size());
  frame.push_back(static_cast<char>(kFoxgloveMessageDataOpcode));
  AppendLittleEndian(frame, subscription_id, 4);
  AppendLittleEndian(frame, timestamp_ns, 8);
  frame.append(payload);
  return frame;
}

std::string TimeFrame(std::uint64_t timestamp_ns) {
  std::string frame;
  frame.push_back(static_cast<char>(kFoxgloveTimeOpcode));
  AppendLittleEndian(frame, timestamp_ns, 8);
  return frame;
}

FoxgloveClientMessage ParseFoxgloveClientMessage(std::string_view text) {
  if (text.size() > kMaxClientMessageBytes)
    Refuse("a client message of " + std::to_string(text.size()) + " bytes is over the limit of " +
           std::to_string(kMaxClientMessageBytes) + " bytes");
  json message;
  try {
    message = ParseJsonBody(text);
  } catch (const std::exception& e) {
    Refuse(std::string("the message is not JSON this server reads: ") + e.what());
  }
  if (!message.is_object()) Refuse("a client message must be a JSON object, got " + Shown(message));
  auto op_it = message.find("op");
  if (op_it == message.end() || !op_it->is_string()) Refuse("a client message needs a string \"op\"");
  const std::string op = op_it->get<std::string>();

  if (op == "subscribe") {
    FoxgloveSubscribe subscribe;
    const json& list = ListField(message, op, "subscriptions");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string at = "subscribe: subscriptions[" + std::to_string(i) + "]";
      if (!list[i].is_object()) Refuse(at + " must be an object {id, channelId}, got " + Shown(list[i]));
      subscribe.subscriptions.push_back({Uint32(Field(list[i], at, "id"), at + ".id"),
                                         Uint32(Field(list[i], at, "channelId"), at + ".channelId")});
    }
    return subscribe;
  }
  if (op == "unsubscribe") {
    FoxgloveUnsubscribe unsubscribe;
    const json& list = ListField(message, op, "subscriptionIds");
    for (std::size_t i = 0; i < list.size(); ++i)
      unsubscribe.subscription_ids.push_back(Uint32(list[i], "unsubscribe: subscriptionIds[" + std::to_string(i) + "]"));
    return unsubscribe;
  }
  if (op == "getParameters") {
    FoxgloveGetParameters get;
    get.names = Names(ListField(message, op, "parameterNames"), "getParameters: parameterNames");
    get.request_id = RequestId(message, op);
    return get;
  }
  if (op == "setParameters") {
    FoxgloveSetParameters set;
    const json& list = ListField(message, op, "parameters");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string at = "setParameters: parameters[" + std::to_string(i) + "]";
      if (!list[i].is_object()) Refuse(at + " must be an object {name, value}, got " + Shown(list[i]));
      const json& name = Field(list[i], at, "name");
      if (!name.is_string()) Refuse(at + ".name must be a string, got " + Shown(name));
      auto value = list[i].find("value");
      set.parameters.push_back({name.get<std::string>(), value == list[i].end() ? json(nullptr) : *value});
    }
    set.request_id = RequestId(message, op);
    return set;
  }
  if (op == "subscribeParameterUpdates" || op == "unsubscribeParameterUpdates") {
    FoxgloveParameterUpdates updates;
    updates.subscribe = op == "subscribeParameterUpdates";
    updates.names = Names(ListField(message, op, "parameterNames"), op + ": parameterNames");
    return updates;
  }
  Refuse("unknown op " + Shown(json(op)) +
         ": this server takes subscribe, unsubscribe, getParameters, setParameters, subscribeParameterUpdates and "
         "unsubscribeParameterUpdates (its capabilities: parameters, parametersSubscribe)");
}

}  // namespace wmrlab
