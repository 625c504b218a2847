#include "server/transport/http_server.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <optional>

#include <sys/resource.h>

#include "server/common/beast.h"
#include "server/transport/http_session.h"
#include "server/transport/session_registry.h"

namespace wmrlab {
namespace {

// Raises the soft RLIMIT_NOFILE towards what `wanted` connections need (up to the hard limit),
// then returns the cap that leaves kReservedDescriptors free, saying so when it is lower.
std::size_t ConnectionCapWithinDescriptorLimit(std::size_t wanted) {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return wanted;
  const rlim_t needed = static_cast<rlim_t>(wanted + kReservedDescriptors);
  if (limit.rlim_cur < needed) {
    rlimit raised = limit;
    raised.rlim_cur = limit.rlim_max == RLIM_INFINITY ? needed : std::min(needed, limit.rlim_max);
    if (setrlimit(RLIMIT_NOFILE, &raised) == 0) limit = raised;
  }
  if (limit.rlim_cur >= needed) return wanted;
  const auto available = static_cast<std::size_t>(limit.rlim_cur);
  const std::size_t cap = available > 2 * kReservedDescriptors ? available - kReservedDescriptors : std::max<std::size_t>(available / 2, 1);
  std::fprintf(stderr,
               "wmrlab server: max connections lowered from %zu to %zu: the open-file limit (ulimit -n) is %zu and "
               "%zu descriptors stay reserved for the store and files\n",
               wanted, cap, available, kReservedDescriptors);
  return cap;
}

}  // namespace

bool IsLoopbackAddress(const std::string& address) {
  beast::error_code ec;
  const net::ip::address parsed = net::ip::make_address(address, ec);
  if (ec) throw ServerStartError("not an IP address: \"" + address + "\"");
  return parsed.is_loopback();
}

struct HttpServer::Impl {
  net::io_context context;
  net::strand<net::io_context::executor_type> strand{context.get_executor()};
  tcp::acceptor acceptor{strand};
  net::steady_timer grace_timer{strand};
  net::steady_timer accept_retry{strand};
  std::optional<net::signal_set> signals;
  std::shared_ptr<ServerShared> shared = std::make_shared<ServerShared>();
  std::atomic<bool> stopping{false};

  std::chrono::milliseconds accept_backoff{0};
  std::chrono::steady_clock::time_point last_accept_log{};
  std::size_t accept_logs_suppressed = 0;

  // On the strand.
  void Accept() {
    acceptor.async_accept(net::make_strand(context), [this](beast::error_code ec, tcp::socket socket) {
      if (!acceptor.is_open() || ec == net::error::operation_aborted) return;
      if (ec) {
        // E.g. out of file descriptors (EMFILE, ENFILE): back off rather than spin, and say so
        // once a second at most rather than flood the log.
        accept_backoff = std::clamp(accept_backoff * 2, std::chrono::milliseconds(10), std::chrono::milliseconds(1000));
        LogAcceptFailure(ec);
        accept_retry.expires_after(accept_backoff);
        accept_retry.async_wait([this](beast::error_code wait_ec) {
          if (!wait_ec && acceptor.is_open()) Accept();
        });
        return;
      }
      accept_backoff = std::chrono::milliseconds(0);
      // Small messages go out at once: an external controller's lock-step step/command pair
      // and a viewer's frames must not wait for Nagle's algorithm to coalesce them with a
      // reply that never comes before the peer's delayed ACK. A failure only costs latency.
      beast::error_code no_delay_ec;
      socket.set_option(tcp::no_delay(true), no_delay_ec);
      Admit(std::move(socket));
      Accept();
    });
  }

  void LogAcceptFailure(const beast::error_code& ec) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_accept_log < std::chrono::seconds(1)) {
      ++accept_logs_suppressed;
      return;
    }
    std::fprintf(stderr, "wmrlab server: accept failed: %s (retrying in %lld ms; %zu such lines suppressed)\n",
                 ec.message().c_str(), static_cast<long long>(accept_backoff.count()), accept_logs_suppressed);
    last_accept_log = now;
    accept_logs_suppressed = 0;
  }

  void Admit(tcp::socket socket) {
    beast::error_code ec;
    const tcp::endpoint remote = socket.remote_endpoint(ec);
    if (ec) return;  // gone already
    ConnectionLimiter::Admission admission = shared->limiter->TryAcquire(remote.address().to_string());
    if (admission.slot) {
      StartHttpSession(std::move(socket), shared, std::move(admission.slot));
    } else {
      RefuseConnection(std::move(socket), shared, admission.refusal);
    }
  }

  // On the strand.
  void BeginStop() {
    beast::error_code ignored;
    acceptor.close(ignored);
    accept_retry.cancel();
    if (signals) signals->cancel(ignored);
    grace_timer.expires_after(shared->options.stop_grace);
    grace_timer.async_wait([this](beast::error_code ec) {
      if (!ec) context.stop();  // grace over: cut off what is left
    });
    shared->registry->StopAll([this] {
      // Last connection closed (called on any thread). Nothing left is worth waiting for: a
      // closed session a route still holds may keep an idle timer armed for minutes, so end the
      // I/O loop now instead of waiting for the work to run out.
      net::post(strand, [this] {
        grace_timer.cancel();
        context.stop();
      });
    });
  }
};

HttpServer::HttpServer(HttpServerOptions options, std::shared_ptr<const Router> router)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  impl_->shared->options = options_;
  impl_->shared->router = std::move(router);
}

HttpServer::~HttpServer() {
  Stop();
  Wait();
  // Destroying the io_context destroys the handlers still queued in it, and with them sessions
  // whose last owner they were; each removes itself from the registry, and the last one would
  // run StopAll's callback, which posts to the strand being destroyed (a crash on SIGTERM with
  // viewers connected). Nothing is waiting for that callback any more.
  impl_->shared->registry->ForgetOnEmpty();
}

void HttpServer::Start() {
  if (!impl_->shared->router) throw ServerStartError("no router");
  if (!IsLoopbackAddress(options_.address) && options_.token.empty())
    throw ServerStartError("refusing to listen on " + options_.address +
                           ", which is not a loopback address, without a token: set one (WMRLAB_TOKEN) so that "
                           "only holders of it can start, change or delete runs");
  if (options_.threads < 1) throw ServerStartError("threads must be at least 1");
  if (options_.request_threads < 1) throw ServerStartError("request threads must be at least 1");
  if (options_.max_connections < 1 || options_.max_connections_per_client < 1)
    throw ServerStartError("the connection caps must be at least 1");
  effective_max_connections_ = ConnectionCapWithinDescriptorLimit(options_.max_connections);
  impl_->shared->limiter =
      std::make_shared<ConnectionLimiter>(effective_max_connections_, options_.max_connections_per_client);
  impl_->shared->pool = std::make_shared<RequestPool>(options_.request_threads, options_.request_queue);

  beast::error_code ec;
  const tcp::endpoint endpoint(net::ip::make_address(options_.address), options_.port);
  auto fail = [&](const char* what) {
    throw ServerStartError(std::string(what) + " " + options_.address + ":" + std::to_string(options_.port) + ": " +
                           ec.message());
  };
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (ec) fail("cannot open a socket for");
  impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (ec) fail("cannot set SO_REUSEADDR for");
  impl_->acceptor.bind(endpoint, ec);
  if (ec) fail("cannot bind");
  impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) fail("cannot listen on");
  port_ = impl_->acceptor.local_endpoint().port();
  impl_->shared->router->Bind(options_.address, port_);  // Host and Origin are checked against it

  if (options_.handle_signals) {
    impl_->signals.emplace(impl_->strand, SIGINT, SIGTERM);
    impl_->signals->async_wait([this](beast::error_code signal_ec, int) {
      if (!signal_ec) Stop();
    });
  }
  net::dispatch(impl_->strand, [this] { impl_->Accept(); });
  for (int i = 0; i < options_.threads; ++i) threads_.emplace_back([this] { impl_->context.run(); });
}

void HttpServer::Stop() {
  if (impl_->stopping.exchange(true)) return;
  net::post(impl_->strand, [this] { impl_->BeginStop(); });
}

void HttpServer::Wait() {
  for (auto& thread : threads_)
    if (thread.joinable()) thread.join();
  threads_.clear();
  // The pool's jobs hold sessions whose sockets belong to the I/O context: end them before it.
  if (impl_->shared->pool) impl_->shared->pool->Stop();
}

std::size_t HttpServer::connections() const { return impl_->shared->registry->size(); }

}  // namespace wmrlab
