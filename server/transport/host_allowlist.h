#pragma once
// Which names this server answers to, against DNS rebinding: a page on evil.example whose name
// the attacker re-points at 127.0.0.1 talks to us with `Host: evil.example:P` and a matching
// `Origin: http://evil.example:P`, so comparing Origin with Host proves nothing. Both are
// compared with a fixed list instead: 127.0.0.1:P, localhost:P, [::1]:P (P the bound port), the
// bound address itself when it is not a wildcard, and the names an operator adds
// (--allowed-host, WMRLAB_ALLOWED_HOSTS). A name given without a port matches the bound port.
//
// Names compare case-insensitively; a Host or Origin without a port means port 80 (what a
// browser sends for the default port). The port is learnt after bind (the server may bind port
// 0): until Bind() is called, the port is not compared (only a Router used without a server,
// as in unit tests, is ever unbound).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace wmrlab {

// A host[:port] as it appears in a Host header or an Origin ("localhost:8080", "[::1]:80").
struct HostAndPort {
  std::string host;             // lower-case; an IPv6 address keeps its brackets
  std::optional<unsigned> port;  // absent: not written
};

// Parses "name", "name:port", "[v6]", "[v6]:port"; nullopt for anything else (empty name, a
// port that is not 1..65535, characters a host name cannot hold, user info, a path).
std::optional<HostAndPort> ParseHostAndPort(std::string_view text);

class HostAllowlist {
 public:
  // Throws std::invalid_argument naming a NAME that ParseHostAndPort refuses (a bare IPv6
  // address such as "fe80::1" is accepted and bracketed).
  explicit HostAllowlist(std::vector<std::string> extra_names = {});

  // Sets the bound address and port; a wildcard address (0.0.0.0, ::) adds no name.
  void Bind(std::string_view address, unsigned short port);

  // The value of a Host header.
  bool AllowsHost(std::string_view host_header) const;
  // The value of an Origin header: "http://" + an allowed host; "null", https: and the rest are not.
  bool AllowsOrigin(std::string_view origin_header) const;

  // "127.0.0.1:8080, localhost:8080, [::1]:8080, lab.example:8080" for error messages.
  std::string Describe() const;

 private:
  bool Allows(const HostAndPort& candidate) const;

  std::vector<HostAndPort> names_;  // the loopback names, the bound address, the extra names
  unsigned short port_ = 0;          // 0: not bound yet
};

// The foreign web pages an operator lets open WebSocket connections (--allow-origin, e.g. a hosted
// viewer such as https://app.foxglove.dev): exact origins "scheme://host[:port]", scheme http or
// https, no path; a port left out means the scheme's default (80, 443). Names compare
// case-insensitively. Only the upgrades of routes that take listed origins consult it
// (WebSocketRoute::listed_origins in server/transport/router.h); REST stays closed to them.
class OriginAllowlist {
 public:
  // Throws std::invalid_argument naming an ORIGIN that is not of that form.
  explicit OriginAllowlist(std::vector<std::string> origins = {});

  bool Allows(std::string_view origin_header) const;
  bool empty() const { return origins_.empty(); }

 private:
  struct Origin {
    std::string scheme;  // "http" or "https"
    HostAndPort host;    // port always set
  };
  static std::optional<Origin> Parse(std::string_view text);
  std::vector<Origin> origins_;
};

}  // namespace wmrlab
