#pragma once
// The error.field of a request Beast could not parse (the rule is ApiError's, server/common/json_response.h):
// the request line's part when the line is at fault, "headers" for the header section, "" for a
// body whose framing (chunks) is broken.

#include <string_view>

#include "server/common/beast.h"

namespace wmrlab {

inline std::string_view MalformedRequestField(const boost::beast::error_code& ec) {
  namespace http = boost::beast::http;
  if (ec == http::error::bad_method) return "method";
  if (ec == http::error::bad_target || ec == http::error::bad_version) return "target";
  if (ec == http::error::bad_chunk || ec == http::error::bad_chunk_extension) return "";
  return "headers";  // bad_field, bad_value, bad_content_length, bad_transfer_encoding, line endings...
}

}  // namespace wmrlab
