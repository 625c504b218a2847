#pragma once
// Every Boost.Asio/Beast header the server uses, included in one place. GCC 12 reports two
// false positives inside these system headers after inlining them into our code, which -Werror
// would turn into build failures: -Wnull-dereference in Asio's scheduler (scheduler.ipp, -O3)
// and -Wmaybe-uninitialized on a boost::optional in Beast's HTTP parser (-O2 with sanitizers).
// The pragmas silence exactly those warnings for locations in these headers, nothing of ours.

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#if defined(__GNUC__) && !defined(__clang__)  // clang (the fuzz build) has no -Wmaybe-uninitialized
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#pragma GCC diagnostic pop

namespace wmrlab {

// The short names the transport files and their tests use for Beast and Asio (http is in
// server/common/http_types.h).
namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
namespace net = boost::asio;
using tcp = boost::asio::ip::tcp;

}  // namespace wmrlab
