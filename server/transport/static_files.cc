#include "server/transport/static_files.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "server/common/json_response.h"

namespace wmrlab {
namespace {

namespace fs = std::filesystem;

Response NotFound() {
  return ErrorResponse(http::status::not_found, "not_found", "no such file", "target");
}

// True when every '/'-separated segment after the leading '/' is a plain file or directory
// name. The trailing segment may be empty ("/", "/docs/") to ask for a directory's index.
bool IsPlainPath(std::string_view path) {
  if (path.empty() || path.front() != '/') return false;
  if (path.find('\0') != path.npos || path.find('\\') != path.npos) return false;
  std::size_t start = 1;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    const std::string_view segment = path.substr(start, end - start);
    const bool last = end == path.size();
    if (segment.empty() && !last) return false;  // "//"
    if (!segment.empty() && segment.front() == '.') return false;  // ".", "..", hidden files
    start = end + 1;
  }
  return true;
}

// Component-wise: is `inner` equal to or below `outer` (both canonical)?
bool IsWithin(const fs::path& inner, const fs::path& outer) {
  auto [outer_end, inner_end] = std::mismatch(outer.begin(), outer.end(), inner.begin(), inner.end());
  (void)inner_end;
  return outer_end == outer.end();
}

}  // namespace

StaticFiles::StaticFiles(const fs::path& root, std::uintmax_t max_file_bytes) : max_file_bytes_(max_file_bytes) {
  std::error_code ec;
  root_ = fs::canonical(root, ec);
  if (ec || !fs::is_directory(root_))
    throw std::runtime_error("static files: " + root.string() + " is not a directory" +
                             (ec ? " (" + ec.message() + ")" : std::string()));
}

Response StaticFiles::Serve(std::string_view path) const {
  if (!IsPlainPath(path)) return NotFound();
  fs::path candidate = root_ / fs::path(std::string(path.substr(1)));
  std::error_code ec;
  if (path.back() == '/' || fs::is_directory(candidate, ec)) candidate /= "index.html";
  const fs::path resolved = fs::canonical(candidate, ec);
  if (ec || !IsWithin(resolved, root_)) return NotFound();
  if (!fs::is_regular_file(resolved, ec) || ec) return NotFound();
  const std::uintmax_t size = fs::file_size(resolved, ec);
  if (ec || size > max_file_bytes_) return NotFound();

  std::ifstream in(resolved, std::ios::binary);
  if (!in) return NotFound();
  std::string body(static_cast<std::size_t>(size), '\0');
  in.read(body.data(), static_cast<std::streamsize>(body.size()));
  if (in.gcount() != static_cast<std::streamsize>(body.size())) return NotFound();  // changed while read

  Response response{http::status::ok, 11};
  response.set(http::field::content_type, std::string(ContentTypeFor(resolved)));
  // The dashboard changes between builds; revalidate instead of caching stale modules.
  response.set(http::field::cache_control, "no-cache");
  response.set("X-Content-Type-Options", "nosniff");
  // The dashboard drives the server: no other page may frame it (clickjacking), and the
  // address it was opened with (which may carry ?token=) is not passed on as a Referer.
  response.set("X-Frame-Options", "DENY");
  response.set("Content-Security-Policy", "frame-ancestors 'none'");
  response.set("Referrer-Policy", "no-referrer");
  response.body() = std::move(body);
  response.prepare_payload();
  return response;
}

std::string_view ContentTypeFor(const fs::path& file) {
  std::string extension = file.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const std::pair<std::string_view, std::string_view> kTypes[] = {
      {".html", "text/html; charset=utf-8"},
      {".htm", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json; charset=utf-8"},
      {".map", "application/json; charset=utf-8"},
      {".txt", "text/plain; charset=utf-8"},
      {".md", "text/markdown; charset=utf-8"},
      {".csv", "text/csv; charset=utf-8"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},
      {".gif", "image/gif"},
      {".webp", "image/webp"},
      {".ico", "image/x-icon"},
      {".woff", "font/woff"},
      {".woff2", "font/woff2"},
      {".wasm", "application/wasm"},
  };
  for (const auto& [ext, type] : kTypes)
    if (extension == ext) return type;
  return "application/octet-stream";
}

}  // namespace wmrlab
