#pragma once
// The HTTP message types every server file shares: a request and a response with string bodies
// (API bodies are small JSON; static files are read whole, they are a few hundred KiB).

#include <string_view>

#include "server/common/beast.h"

namespace wmrlab {

namespace http = boost::beast::http;
using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

// Beast 1.74 spells string_view as boost::string_view; these convert without copying.
inline std::string_view ToStd(boost::beast::string_view view) { return {view.data(), view.size()}; }
inline boost::beast::string_view ToBeast(std::string_view view) { return {view.data(), view.size()}; }

}  // namespace wmrlab
