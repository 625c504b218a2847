#include "server/transport/host_allowlist.h"

#include <algorithm>
#include <cctype>
#include <stdexcept>

namespace wmrlab {
namespace {

constexpr unsigned kDefaultHttpPort = 80;

bool IsNameCharacter(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_';
}

bool IsAddressCharacter(char c) {  // inside [ ]: IPv6, possibly with an embedded IPv4
  return std::isxdigit(static_cast<unsigned char>(c)) || c == ':' || c == '.';
}

std::string Lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::optional<unsigned> ParsePort(std::string_view digits) {
  if (digits.empty() || digits.size() > 5) return std::nullopt;
  unsigned port = 0;
  for (char c : digits) {
    if (c < '0' || c > '9') return std::nullopt;
    port = port * 10 + static_cast<unsigned>(c - '0');
  }
  if (port == 0 || port > 65535) return std::nullopt;
  return port;
}

// "[" + address + "]", written out: GCC 12 warns (-Wrestrict, a false positive) on the
// operator+ spelling.
std::string Bracketed(std::string_view address) {
  std::string out;
  out.reserve(address.size() + 2);
  out += '[';
  out += address;
  out += ']';
  return out;
}

bool IsWildcard(std::string_view address) { return address == "0.0.0.0" || address == "::" || address.empty(); }

}  // namespace

std::optional<HostAndPort> ParseHostAndPort(std::string_view text) {
  HostAndPort parsed;
  std::string_view rest;
  if (!text.empty() && text.front() == '[') {
    const std::size_t close = text.find(']');
    if (close == text.npos || close == 1) return std::nullopt;
    const std::string_view address = text.substr(1, close - 1);
    if (!std::all_of(address.begin(), address.end(), IsAddressCharacter)) return std::nullopt;
    parsed.host = Bracketed(Lower(address));
    rest = text.substr(close + 1);
  } else {
    const std::size_t colon = text.find(':');
    const std::string_view name = text.substr(0, colon);
    if (name.empty() || !std::all_of(name.begin(), name.end(), IsNameCharacter)) return std::nullopt;
    parsed.host = Lower(name);
    rest = colon == text.npos ? std::string_view() : text.substr(colon);
  }
  if (rest.empty()) return parsed;
  if (rest.front() != ':') return std::nullopt;
  parsed.port = ParsePort(rest.substr(1));
  if (!parsed.port) return std::nullopt;
  return parsed;
}

HostAllowlist::HostAllowlist(std::vector<std::string> extra_names) {
  names_ = {{"127.0.0.1", std::nullopt}, {"localhost", std::nullopt}, {"[::1]", std::nullopt}};
  for (const std::string& name : extra_names) {
    // A bare IPv6 address ("fe80::1") has more than one ':'; it is meant without a port.
    const bool bare_ipv6 = std::count(name.begin(), name.end(), ':') > 1 && name.front() != '[';
    auto parsed = ParseHostAndPort(bare_ipv6 ? Bracketed(name) : name);
    if (!parsed)
      throw std::invalid_argument("--allowed-host '" + name +
                                  "' is not a host name or address with an optional :port (e.g. lab.example or "
                                  "lab.example:8080)");
    names_.push_back(std::move(*parsed));
  }
}

void HostAllowlist::Bind(std::string_view address, unsigned short port) {
  port_ = port;
  if (IsWildcard(address)) return;
  const std::string host = address.find(':') != address.npos ? Bracketed(address) : std::string(address);
  auto parsed = ParseHostAndPort(host);
  if (!parsed) return;
  for (const HostAndPort& name : names_)
    if (name.host == parsed->host && !name.port) return;  // 127.0.0.1 is on the list already
  names_.push_back(std::move(*parsed));
}

bool HostAllowlist::Allows(const HostAndPort& candidate) const {
  const unsigned candidate_port = candidate.port.value_or(kDefaultHttpPort);
  for (const HostAndPort& name : names_) {
    if (name.host != candidate.host) continue;
    if (name.port) {
      if (*name.port == candidate_port) return true;
    } else if (port_ == 0 || port_ == candidate_port) {
      return true;
    }
  }
  return false;
}

bool HostAllowlist::AllowsHost(std::string_view host_header) const {
  auto parsed = ParseHostAndPort(host_header);
  return parsed && Allows(*parsed);
}

bool HostAllowlist::AllowsOrigin(std::string_view origin_header) const {
  // The server speaks plain HTTP: its own pages have an http: origin, and an Origin carries no
  // path (a trailing '/' is not one either).
  constexpr std::string_view kScheme = "http://";
  if (origin_header.substr(0, kScheme.size()) != kScheme) return false;
  auto parsed = ParseHostAndPort(origin_header.substr(kScheme.size()));
  return parsed && Allows(*parsed);
}

std::string HostAllowlist::Describe() const {
  std::string out;
  for (const HostAndPort& name : names_) {
    if (!out.empty()) out += ", ";
    out += name.host;
    const unsigned port = name.port.value_or(port_);
    if (port != 0) {
      out += ':';
      out += std::to_string(port);
    }
  }
  return out;
}

std::optional<OriginAllowlist::Origin> OriginAllowlist::Parse(std::string_view text) {
  const std::size_t separator = text.find("://");
  if (separator == text.npos) return std::nullopt;
  Origin origin;
  origin.scheme = Lower(text.substr(0, separator));
  if (origin.scheme != "http" && origin.scheme != "https") return std::nullopt;
  auto host = ParseHostAndPort(text.substr(separator + 3));
  if (!host) return std::nullopt;
  if (!host->port) host->port = origin.scheme == "https" ? 443u : kDefaultHttpPort;
  origin.host = std::move(*host);
  return origin;
}

OriginAllowlist::OriginAllowlist(std::vector<std::string> origins) {
  for (const std::string& text : origins) {
    auto origin = Parse(text);
    if (!origin)
      throw std::invalid_argument("--allow-origin '" + text +
                                  "' is not an origin: scheme http or https, a host name and an optional :port, no "
                                  "path (e.g. https://app.foxglove.dev)");
    origins_.push_back(std::move(*origin));
  }
}

bool OriginAllowlist::Allows(std::string_view origin_header) const {
  if (origins_.empty()) return false;
  auto candidate = Parse(origin_header);
  if (!candidate) return false;
  for (const Origin& origin : origins_)
    if (origin.scheme == candidate->scheme && origin.host.host == candidate->host.host &&
        origin.host.port == candidate->host.port)
      return true;
  return false;
}

}  // namespace wmrlab
