// --allow-origin: the operator's listed foreign origins (server/transport/host_allowlist.h,
// OriginAllowlist) and where the router takes them: the upgrades of routes with listed_origins,
// nothing else.

#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "server/common/json_response.h"
#include "server/transport/host_allowlist.h"
#include "server/transport/router.h"

namespace wmrlab {
namespace {

TEST(OriginAllowlistTest, ExactOriginsWithTheSchemesDefaultPort) {
  OriginAllowlist origins({"https://app.foxglove.dev", "http://viewer.example:8081"});
  EXPECT_TRUE(origins.Allows("https://app.foxglove.dev"));
  EXPECT_TRUE(origins.Allows("https://APP.Foxglove.dev:443"));
  EXPECT_TRUE(origins.Allows("http://viewer.example:8081"));
  EXPECT_FALSE(origins.Allows("http://app.foxglove.dev"));         // another scheme
  EXPECT_FALSE(origins.Allows("https://app.foxglove.dev:8443"));   // another port
  EXPECT_FALSE(origins.Allows("https://app.foxglove.dev.evil.example"));
  EXPECT_FALSE(origins.Allows("https://app.foxglove.dev/"));       // an Origin has no path
  EXPECT_FALSE(origins.Allows("http://viewer.example"));           // port 80, not 8081
  EXPECT_FALSE(origins.Allows("null"));
  EXPECT_FALSE(OriginAllowlist{}.Allows("https://app.foxglove.dev"));
}

TEST(OriginAllowlistTest, WhatIsNotAnOriginIsRefusedNamingIt) {
  for (const char* bad : {"app.foxglove.dev", "ftp://x.example", "https://x.example/path", "https://", "https://a b"}) {
    try {
      OriginAllowlist origins({bad});
      ADD_FAILURE() << bad << " was taken";
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find(std::string("'") + bad + "'"), std::string::npos) << error.what();
    }
  }
}

Request Upgrade(const std::string& target, const std::string& origin) {
  Request request{http::verb::get, target, 11};
  request.set(http::field::host, "127.0.0.1:8080");
  request.set(http::field::origin, origin);
  return request;
}

TEST(OriginAllowlistTest, OnlyTheUpgradeOfARouteThatTakesListedOriginsLetsThemIn) {
  RouterOptions options;
  options.allowed_origins = {"https://app.foxglove.dev"};
  WebSocketRoute listed;
  listed.pattern = "/foxglove";
  listed.listed_origins = true;
  WebSocketRoute own;
  own.pattern = "/ws/runs/{id}";
  Route rest;
  rest.method = http::verb::get;
  rest.pattern = "/api/runs";
  rest.handler = [](const RouteRequest&) { return JsonResponse(http::status::ok, nlohmann::json::object()); };
  Router router({rest}, {listed, own}, options);
  router.Bind("127.0.0.1", 8080);

  auto decision = router.Upgrade(Upgrade("/foxglove", "https://app.foxglove.dev"));
  EXPECT_FALSE(decision.refusal);
  EXPECT_EQ(decision.route->pattern, "/foxglove");
  decision = router.Upgrade(Upgrade("/foxglove", "https://evil.example"));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::forbidden);
  decision = router.Upgrade(Upgrade("/ws/runs/1", "https://app.foxglove.dev"));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::forbidden);
  Request get{http::verb::get, "/api/runs", 11};
  get.set(http::field::host, "127.0.0.1:8080");
  get.set(http::field::origin, "https://app.foxglove.dev");
  EXPECT_EQ(router.Handle(get).result(), http::status::forbidden);
  // The server's own pages as ever.
  EXPECT_FALSE(router.Upgrade(Upgrade("/ws/runs/1", "http://127.0.0.1:8080")).refusal);
}

}  // namespace
}  // namespace wmrlab
