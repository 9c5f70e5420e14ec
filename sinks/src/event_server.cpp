// SPDX-License-Identifier: Apache-2.0
#include "takens/sinks/event_server.hpp"

#include <dlfcn.h>
#include <microhttpd.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <unordered_set>

namespace takens::sinks {

void parse_host_port(const std::string& text, std::string& host, std::uint16_t& port) {
  const auto bad = [&](const char* why) {
    return std::invalid_argument("'" + text + "': expected HOST:PORT (" + why + ")");
  };
  std::string h, p;
  if (!text.empty() && text[0] == '[') {  // [v6 address]:port
    const auto close = text.find(']');
    if (close == std::string::npos || close + 1 >= text.size() || text[close + 1] != ':')
      throw bad("an IPv6 address goes in brackets, [::1]:8080");
    h = text.substr(1, close - 1);
    p = text.substr(close + 2);
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos) throw bad("no port");
    h = text.substr(0, colon);
    p = text.substr(colon + 1);
    if (h.find(':') != std::string::npos) throw bad("an IPv6 address goes in brackets, [::1]:8080");
  }
  if (h.empty()) throw bad("no host; 127.0.0.1 is this machine only, 0.0.0.0 every interface");
  if (p.empty() || p.size() > 5 || p.find_first_not_of("0123456789") != std::string::npos ||
      std::stoul(p) > 65535)
    throw bad("the port is a number from 0 to 65535");
  host = h;
  port = static_cast<std::uint16_t>(std::stoul(p));
}

namespace {

// The functions of libmicrohttpd the server calls, each named once: X(name) for MHD_name.
#define TAKENS_MHD_FUNCTIONS(X)    \
  X(start_daemon)                  \
  X(stop_daemon)                   \
  X(create_response_from_buffer)   \
  X(create_response_from_callback) \
  X(add_response_header)           \
  X(set_response_options)          \
  X(destroy_response)              \
  X(queue_response)                \
  X(get_connection_info)           \
  X(set_connection_option)         \
  X(suspend_connection)            \
  X(resume_connection)

// libmicrohttpd is loaded when a server starts, not at every start of the program: Debian's
// links GnuTLS and the libraries under it, which `takens replay` or `eval` never need.
struct Microhttpd {
#define TAKENS_MHD(name) decltype(&::MHD_##name) name = nullptr;
  TAKENS_MHD_FUNCTIONS(TAKENS_MHD)
#undef TAKENS_MHD
  std::string error;  // why it could not be loaded; empty when it was
};

const Microhttpd& load_microhttpd() {
  static const Microhttpd m = [] {
    Microhttpd r;
    void* lib = dlopen(TAKENS_MICROHTTPD_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
      const char* e = dlerror();
      r.error =
          std::string("cannot load " TAKENS_MICROHTTPD_SONAME ": ") + (e ? e : "dlopen failed");
      return r;
    }
#define TAKENS_MHD(name)                                                 \
  r.name = reinterpret_cast<decltype(r.name)>(dlsym(lib, "MHD_" #name)); \
  if (!r.name && r.error.empty()) r.error = TAKENS_MICROHTTPD_SONAME " has no MHD_" #name;
    TAKENS_MHD_FUNCTIONS(TAKENS_MHD)
#undef TAKENS_MHD
    return r;  // the library stays loaded for the rest of the run
  }();
  return m;
}

// Only called once a server exists, that is after load_microhttpd() succeeded.
const Microhttpd& mhd() {
  return load_microhttpd();
}

// A stream's bytes go to libmicrohttpd in blocks of at most this size.
constexpr std::size_t kBlockBytes = 64 * 1024;
// How often the watcher looks for browsers that closed a stream that has nothing to send.
constexpr auto kWatchEvery = std::chrono::milliseconds(100);
// At the stop, how long the streams may take to send the events still queued for them (the
// last forecasts, which a loaded machine's MHD thread may not have sent yet): a browser that
// does not read holds the end up no longer than this.
constexpr auto kFlushAtStop = std::chrono::milliseconds(2000);

// One TCP connection: whether a request on it reached the handler (the rest, closed without
// one, were malformed, too large, timed out or empty: counted as bad requests).
struct Connection {
  bool answered = false;
};

// The tag of a request that counts towards max_clients (MHD's per-request context).
int counted_tag = 0;

// libmicrohttpd's fixed answers, made once and shared by every connection.
MHD_Response* fixed_response(const std::string& body, const char* type) {
  MHD_Response* r = mhd().create_response_from_buffer(body.size(), const_cast<char*>(body.data()),
                                                      MHD_RESPMEM_MUST_COPY);
  if (!r) throw std::runtime_error("--serve: libmicrohttpd could not make a response");
  mhd().add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
  mhd().add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
  mhd().add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
  return r;
}

}  // namespace

struct EventServer::Impl {
  // An open /events stream. Owned by its MHD response: made in the handler, deleted by the
  // response's free callback when the connection ends.
  struct Stream {
    Impl* server = nullptr;
    MHD_Connection* connection = nullptr;
    int fd = -1;
    std::deque<std::shared_ptr<const std::string>> queue;  // bounded by queue_events
    std::shared_ptr<const std::string> current;            // being sent, from `offset`
    std::size_t offset = 0;
    bool suspended = false;  // waiting for publish() (MHD does not watch the socket then)
    bool gone = false;       // the browser closed it while suspended
  };

  ServerSettings options;
  std::string page;
  MHD_Daemon* daemon = nullptr;
  MHD_Response* page_response = nullptr;
  MHD_Response* not_found = nullptr;
  MHD_Response* bad_method = nullptr;
  MHD_Response* busy = nullptr;

  mutable std::mutex mutex;
  std::condition_variable wake;   // the watcher: stop now
  std::condition_variable ended;  // a stream ended (the stop waits for them all)
  bool stopping = false;
  std::unordered_set<Stream*> streams;
  std::shared_ptr<const std::string> retained;
  std::size_t active = 0;  // requests being answered, against max_clients
  ServerStats stats;
  std::thread watcher;

  // What MHD calls: a request whose line and headers arrived (GET /, GET /events, the rest).
  static MHD_Result on_request(void* cls, MHD_Connection* connection, const char* url,
                               const char* method, const char* /*version*/,
                               const char* /*upload_data*/, std::size_t* upload_size,
                               void** request) {
    Impl& self = *static_cast<Impl*>(cls);
    if (*request != nullptr) {  // a body after the answer was queued: discarded
      *upload_size = 0;
      return MHD_YES;
    }
    if (const MHD_ConnectionInfo* info =
            mhd().get_connection_info(connection, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
        info && info->socket_context)
      static_cast<Connection*>(info->socket_context)->answered = true;
    MHD_Response* answer = nullptr;
    unsigned status = MHD_HTTP_OK;
    {
      std::lock_guard<std::mutex> lock(self.mutex);
      if (self.active >= self.options.max_clients) {
        ++self.stats.bad_request;
        answer = self.busy;
        status = MHD_HTTP_SERVICE_UNAVAILABLE;
      } else {
        ++self.active;
        *request = &counted_tag;
        if (std::strcmp(method, MHD_HTTP_METHOD_GET) != 0) {
          ++self.stats.bad_method;
          answer = self.bad_method;
          status = MHD_HTTP_METHOD_NOT_ALLOWED;
        } else if (std::strcmp(url, "/") == 0) {
          ++self.stats.pages;
          answer = self.page_response;
        } else if (std::strcmp(url, "/events") != 0) {
          ++self.stats.not_found;
          answer = self.not_found;
          status = MHD_HTTP_NOT_FOUND;
        }
      }
    }
    if (answer) return mhd().queue_response(connection, status, answer);
    return self.open_stream(connection);
  }

  MHD_Result open_stream(MHD_Connection* connection) {
    auto stream = std::make_unique<Stream>();
    stream->server = this;
    stream->connection = connection;
    if (const MHD_ConnectionInfo* info =
            mhd().get_connection_info(connection, MHD_CONNECTION_INFO_CONNECTION_FD))
      stream->fd = info->connect_fd;
    stream->current =
        std::make_shared<const std::string>("retry: " + std::to_string(options.retry_ms) + "\n\n");
    Stream* s = stream.get();
    MHD_Response* r = mhd().create_response_from_callback(MHD_SIZE_UNKNOWN, kBlockBytes,
                                                          &read_stream, s, &free_stream);
    if (!r) return MHD_NO;  // MHD closes the connection
    stream.release();       // the response owns it now (free_stream)
    // No chunked transfer coding: the events as they are, up to the connection's end.
    mhd().set_response_options(r, MHD_RF_HTTP_1_0_COMPATIBLE_STRICT, MHD_RO_END);
    mhd().add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "text/event-stream");
    mhd().add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++stats.streams;
      if (retained) s->queue.push_back(retained);
      streams.insert(s);
    }
    // A stream waits for events as long as the browser keeps it open, however slowly it reads.
    mhd().set_connection_option(connection, MHD_CONNECTION_OPTION_TIMEOUT, 0u);
    const MHD_Result queued = mhd().queue_response(connection, MHD_HTTP_OK, r);
    mhd().destroy_response(r);  // the connection keeps its own reference
    return queued;
  }

  // MHD asks for a stream's next bytes: the queued events, or nothing and wait (suspended) until
  // publish() brings some. Suspending here is what keeps MHD's thread from spinning on an idle
  // stream.
  static ssize_t read_stream(void* cls, std::uint64_t /*pos*/, char* buf, std::size_t max) {
    Stream& s = *static_cast<Stream*>(cls);
    Impl& self = *s.server;
    std::lock_guard<std::mutex> lock(self.mutex);
    if (s.gone) return MHD_CONTENT_READER_END_OF_STREAM;
    // At the stop the events already queued are still sent, then the stream ends.
    std::size_t n = 0;
    while (n < max) {
      if (!s.current) {
        if (s.queue.empty()) break;
        s.current = std::move(s.queue.front());
        s.queue.pop_front();
        s.offset = 0;
      }
      const std::size_t take = std::min(max - n, s.current->size() - s.offset);
      std::memcpy(buf + n, s.current->data() + s.offset, take);
      n += take;
      s.offset += take;
      if (s.offset == s.current->size()) s.current.reset();
    }
    if (n == 0) {
      if (self.stopping) return MHD_CONTENT_READER_END_OF_STREAM;
      s.suspended = true;
      mhd().suspend_connection(s.connection);
    }
    return static_cast<ssize_t>(n);
  }

  static void free_stream(void* cls) {
    Stream* s = static_cast<Stream*>(cls);
    {
      std::lock_guard<std::mutex> lock(s->server->mutex);
      s->server->streams.erase(s);
    }
    s->server->ended.notify_all();
    delete s;
  }

  static void on_request_done(void* cls, MHD_Connection*, void** request,
                              MHD_RequestTerminationCode) {
    Impl& self = *static_cast<Impl*>(cls);
    if (*request == &counted_tag) {
      std::lock_guard<std::mutex> lock(self.mutex);
      --self.active;
    }
    *request = nullptr;
  }

  static void on_connection(void* cls, MHD_Connection*, void** context,
                            MHD_ConnectionNotificationCode what) {
    Impl& self = *static_cast<Impl*>(cls);
    if (what == MHD_CONNECTION_NOTIFY_STARTED) {
      *context = new Connection;
      std::lock_guard<std::mutex> lock(self.mutex);
      ++self.stats.connections;
      return;
    }
    const auto* c = static_cast<Connection*>(*context);
    if (c && !c->answered) {
      std::lock_guard<std::mutex> lock(self.mutex);
      ++self.stats.bad_request;
    }
    delete c;
    *context = nullptr;
  }

  // MHD does not watch a suspended connection's socket, so a browser that closes a stream with
  // nothing to send would stay counted until the next event. The watcher looks at those sockets
  // and hands the closed ones back to MHD, which ends them.
  void watch() {
    std::unique_lock<std::mutex> lock(mutex);
    while (!wake.wait_for(lock, kWatchEvery, [this] { return stopping; })) {
      for (Stream* s : streams) {
        if (!s->suspended || s->fd < 0) continue;
        pollfd p{s->fd, POLLRDHUP, 0};
        if (poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR))) {
          s->gone = true;
          s->suspended = false;
          mhd().resume_connection(s->connection);
        }
      }
    }
  }
};

EventServer::EventServer(const ServerSettings& options, std::string page_html)
    : options_(options), impl_(std::make_unique<Impl>()) {
  const std::string where = options_.host + ":" + std::to_string(options_.port);
  if (options_.host.empty()) throw std::runtime_error("--serve: no host given");
  if (const std::string& why = load_microhttpd().error; !why.empty())
    throw std::runtime_error("--serve " + where + ": " + why + " (Debian: libmicrohttpd12)");
  // The socket is bound here rather than by libmicrohttpd, so that exactly the address asked
  // for is listened on (one address family, no dual stack) and a failure names its reason.
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(options_.port);
  if (const int r = getaddrinfo(options_.host.c_str(), port.c_str(), &hints, &found); r != 0)
    throw std::runtime_error("--serve " + where + ": " + gai_strerror(r));
  int listen_fd = -1;
  std::string why = "no address";
  for (addrinfo* ai = found; ai && listen_fd < 0; ai = ai->ai_next) {
    const int fd = socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) continue;
    const int one = 1;
    // A restarted anticipator gets its port back while the old connections sit in TIME_WAIT.
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (ai->ai_family == AF_INET6) setsockopt(fd, IPPROTO_IPV6, IPV6_V6ONLY, &one, sizeof one);
    if (bind(fd, ai->ai_addr, ai->ai_addrlen) == 0 && listen(fd, 16) == 0) {
      listen_fd = fd;
      sockaddr_storage ss{};
      socklen_t len = sizeof ss;
      getsockname(fd, reinterpret_cast<sockaddr*>(&ss), &len);
      port_ = ntohs(ss.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&ss)->sin6_port
                                             : reinterpret_cast<sockaddr_in*>(&ss)->sin_port);
    } else {
      why = std::strerror(errno);
      close(fd);
    }
  }
  freeaddrinfo(found);
  if (listen_fd < 0) throw std::runtime_error("--serve " + where + ": cannot listen: " + why);
  fcntl(listen_fd, F_SETFL, fcntl(listen_fd, F_GETFL) | O_NONBLOCK);

  Impl& im = *impl_;
  im.options = options_;
  im.page = std::move(page_html);
  im.page_response = fixed_response(im.page, "text/html; charset=utf-8");
  im.not_found = fixed_response("not found: / and /events\n", "text/plain");
  im.bad_method = fixed_response("only GET\n", "text/plain");
  mhd().add_response_header(im.bad_method, MHD_HTTP_HEADER_ALLOW, MHD_HTTP_METHOD_GET);
  im.busy = fixed_response("busy\n", "text/plain");
  const unsigned timeout_s =
      static_cast<unsigned>(std::max(1, (options_.request_timeout_ms + 999) / 1000));
  // No MHD_USE_ERROR_LOG: every refused request is counted in stats(), not printed.
  im.daemon = mhd().start_daemon(
      MHD_USE_AUTO_INTERNAL_THREAD | MHD_ALLOW_SUSPEND_RESUME, 0, nullptr, nullptr,
      &Impl::on_request, &im, MHD_OPTION_LISTEN_SOCKET, listen_fd, MHD_OPTION_CONNECTION_LIMIT,
      static_cast<unsigned>(2 * std::max<std::size_t>(options_.max_clients, 1)),
      MHD_OPTION_CONNECTION_TIMEOUT, timeout_s, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
      std::max<std::size_t>(options_.max_request_bytes, 1024), MHD_OPTION_NOTIFY_CONNECTION,
      &Impl::on_connection, &im, MHD_OPTION_NOTIFY_COMPLETED, &Impl::on_request_done, &im,
      MHD_OPTION_END);
  if (!im.daemon) {
    close(listen_fd);
    for (MHD_Response* r : {im.page_response, im.not_found, im.bad_method, im.busy})
      mhd().destroy_response(r);
    throw std::runtime_error("--serve " + where + ": libmicrohttpd did not start");
  }
  im.watcher = std::thread([&im] { im.watch(); });
}

EventServer::~EventServer() {
  Impl& im = *impl_;
  {
    std::unique_lock<std::mutex> lock(im.mutex);
    im.stopping = true;
    // MHD must not be stopped with suspended connections: each is resumed, sends what is still
    // queued for it and then ends.
    for (Impl::Stream* s : im.streams)
      if (s->suspended) {
        s->suspended = false;
        mhd().resume_connection(s->connection);
      }
    im.ended.wait_for(lock, kFlushAtStop, [&im] { return im.streams.empty(); });
  }
  im.wake.notify_all();
  if (im.watcher.joinable()) im.watcher.join();
  mhd().stop_daemon(im.daemon);  // closes the listening socket and every connection left
  for (MHD_Response* r : {im.page_response, im.not_found, im.bad_method, im.busy})
    mhd().destroy_response(r);
}

void EventServer::publish(const std::string& json, bool retain) {
  auto msg = std::make_shared<const std::string>("data: " + json + "\n\n");
  Impl& im = *impl_;
  std::lock_guard<std::mutex> lock(im.mutex);
  ++im.stats.published;
  if (retain) im.retained = msg;
  for (Impl::Stream* s : im.streams) {
    if (s->queue.size() >= options_.queue_events) {
      s->queue.pop_front();
      ++im.stats.dropped;
    }
    s->queue.push_back(msg);
    if (s->suspended) {
      s->suspended = false;
      mhd().resume_connection(s->connection);
    }
  }
}

ServerStats EventServer::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  ServerStats s = impl_->stats;
  s.clients = impl_->streams.size();
  return s;
}

}  // namespace takens::sinks
