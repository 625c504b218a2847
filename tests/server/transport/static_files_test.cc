#include "server/transport/static_files.h"

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "server/transport/router.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

namespace fs = std::filesystem;

void WriteFile(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

// web/ with a few files, and a secret next to it that must never be served.
class StaticFilesTest : public ::testing::Test {
 protected:
  StaticFilesTest() {
    WriteFile(web() / "index.html", "<!doctype html><title>wmrlab</title>");
    WriteFile(web() / "js" / "app.mjs", "export const x = 1;");
    WriteFile(web() / "css" / "site.css", "body{}");
    WriteFile(web() / "data.bin", "\x01\x02");
    WriteFile(web() / "docs" / "index.html", "docs");
    WriteFile(web() / ".env", "TOKEN=1");
    WriteFile(dir_ / "secret.txt", "secret");
    fs::create_symlink(web() / "js" / "app.mjs", web() / "alias.js");      // inside: fine
    fs::create_symlink(dir_ / "secret.txt", web() / "leak.txt");           // file outside
    fs::create_directories(dir_ / "outside");
    WriteFile(dir_ / "outside" / "x.html", "outside");
    fs::create_directory_symlink(dir_ / "outside", web() / "escape");     // directory outside
    files_ = std::make_unique<StaticFiles>(web());
  }

  fs::path web() const { return dir_ / "web"; }

  testing::ScratchDirectory dir_{"wmrlab_static_test"};
  std::unique_ptr<StaticFiles> files_;
};

TEST_F(StaticFilesTest, ServesFilesWithTheirContentTypes) {
  Response response = files_->Serve("/");
  ASSERT_EQ(response.result(), http::status::ok);
  EXPECT_EQ(response.body(), "<!doctype html><title>wmrlab</title>");
  EXPECT_EQ(ToStd(response[http::field::content_type]), "text/html; charset=utf-8");
  EXPECT_EQ(ToStd(response["X-Content-Type-Options"]), "nosniff");

  response = files_->Serve("/js/app.mjs");
  ASSERT_EQ(response.result(), http::status::ok);
  EXPECT_EQ(ToStd(response[http::field::content_type]), "text/javascript; charset=utf-8");
  EXPECT_EQ(ToStd(files_->Serve("/css/site.css")[http::field::content_type]), "text/css; charset=utf-8");
  EXPECT_EQ(ToStd(files_->Serve("/data.bin")[http::field::content_type]), "application/octet-stream");
  EXPECT_EQ(files_->Serve("/docs").body(), "docs");
  EXPECT_EQ(files_->Serve("/docs/").body(), "docs");
  EXPECT_EQ(ContentTypeFor("A.SVG"), "image/svg+xml");
}

TEST_F(StaticFilesTest, RefusesTraversalHiddenAndOddPaths) {
  for (const char* path : {"/../secret.txt", "/js/../../secret.txt", "/./index.html", "/.env", "//index.html",
                           "/js//app.mjs", "/js\\..\\..\\secret.txt", "", "index.html", "/missing.html",
                           "/etc/passwd"}) {
    const Response response = files_->Serve(path);
    EXPECT_EQ(response.result(), http::status::not_found) << path;
    EXPECT_EQ(response.body().find("secret"), std::string::npos) << path;
  }
  EXPECT_EQ(files_->Serve(std::string("/index.html\0.js", 15)).result(), http::status::not_found);
}

TEST_F(StaticFilesTest, FollowsSymlinksOnlyInsideTheRoot) {
  EXPECT_EQ(files_->Serve("/alias.js").result(), http::status::ok);
  EXPECT_EQ(files_->Serve("/leak.txt").result(), http::status::not_found);
  EXPECT_EQ(files_->Serve("/escape/x.html").result(), http::status::not_found);
}

TEST_F(StaticFilesTest, RouterServesStaticFilesOutsideApiOnly) {
  RouterOptions options;
  options.static_files = std::shared_ptr<const StaticFiles>(std::move(files_));
  Router router({}, {}, options);
  Request request{http::verb::get, "/js/app.mjs", 11};
  request.set(http::field::host, "localhost:8080");
  EXPECT_EQ(router.Handle(request).body(), "export const x = 1;");
  // An encoded traversal decodes to "/../secret.txt" and is refused like the plain one.
  request.target("/%2e%2e/secret.txt");
  EXPECT_EQ(router.Handle(request).result(), http::status::not_found);
  request.target("/api/index.html");  // /api/ never falls through to files
  EXPECT_EQ(router.Handle(request).result(), http::status::not_found);
  request.method(http::verb::post);
  request.target("/index.html");
  EXPECT_EQ(router.Handle(request).result(), http::status::not_found);
  request.method(http::verb::head);
  const Response head = router.Handle(request);
  EXPECT_EQ(head.result(), http::status::ok);
  EXPECT_TRUE(head.body().empty());
}

TEST(StaticFilesRootTest, MissingRootIsAnError) {
  EXPECT_THROW(StaticFiles("/nonexistent/wmrlab/web"), std::runtime_error);
}

}  // namespace
}  // namespace wmrlab
