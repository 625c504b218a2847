#pragma once
// Serves the dashboard's files from one directory (web/) and nothing else.
// A request path is refused unless every segment is a plain name: no "..", no ".", no hidden
// (dot) names, no backslash or NUL, no empty segment. The file found is resolved through every
// symlink (std::filesystem::canonical) and must still lie inside the canonical root, so a
// symlink pointing out of web/ is not followed out. Directories serve their index.html. Content
// types come from a fixed table by extension (unknown: application/octet-stream), with
// X-Content-Type-Options: nosniff so a browser never guesses. Every file is sent with
// X-Frame-Options: DENY, Content-Security-Policy: frame-ancestors 'none' (no framing) and
// Referrer-Policy: no-referrer (the page's address may hold ?token=).

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "server/common/http_types.h"

namespace wmrlab {

class StaticFiles {
 public:
  // Throws std::runtime_error when `root` is not an existing directory.
  explicit StaticFiles(const std::filesystem::path& root, std::uintmax_t max_file_bytes = std::uintmax_t{32} << 20);

  // `path` is the percent-decoded request path ("/", "/js/app.js"). 200 with the file, or a
  // JSON 404 (missing, refused or outside the root: the same answer, revealing nothing).
  Response Serve(std::string_view path) const;

  const std::filesystem::path& root() const { return root_; }

 private:
  std::filesystem::path root_;  // canonical
  std::uintmax_t max_file_bytes_;
};

// "text/javascript; charset=utf-8" for ".js", ... by lower-cased extension.
std::string_view ContentTypeFor(const std::filesystem::path& file);

}  // namespace wmrlab
