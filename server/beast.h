#pragma once
// Every Boost.Asio/Beast header the server uses, included in one place. GCC 12 at -O3 reports
// -Wnull-dereference inside Asio's scheduler (scheduler.ipp) after inlining it into our code, a
// false positive in a system header that -Werror would turn into a build failure; the pragma
// silences exactly that warning for these headers and nothing of ours.

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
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
