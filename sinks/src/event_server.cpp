// SPDX-License-Identifier: Apache-2.0
#include "takens/sinks/event_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <map>
#include <stdexcept>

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

std::uint64_t now_ms() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

std::string response(const char* status, const char* type, const std::string& body,
                     const char* extra = "") {
  return std::string("HTTP/1.1 ") + status + "\r\nContent-Type: " + type +
         "\r\nContent-Length: " + std::to_string(body.size()) +
         "\r\nConnection: close\r\nCache-Control: no-store\r\n" + extra + "\r\n" + body;
}

void set_nonblocking(int fd) {
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
}

// A streaming client's bytes not yet written are topped up from its queue up to this size.
constexpr std::size_t kOutBytes = 64 * 1024;

}  // namespace

struct EventServer::Client {
  int fd = -1;
  bool streaming = false;
  bool close_after_write = false;
  std::string in, out;
  std::size_t out_off = 0;
  std::uint64_t deadline_ms = 0;  // the whole request by then
};

struct EventServer::Shared {
  mutable std::mutex mutex;
  std::map<int, std::deque<std::shared_ptr<const std::string>>> queues;  // per stream, by fd
  std::shared_ptr<const std::string> retained;
  ServerStats stats;
};

EventServer::EventServer(const ServerSettings& options, std::string page_html)
    : options_(options), page_(std::move(page_html)), shared_(std::make_unique<Shared>()) {
  const std::string where = options_.host + ":" + std::to_string(options_.port);
  if (options_.host.empty()) throw std::runtime_error("--serve: no host given");
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(options_.port);
  if (const int r = getaddrinfo(options_.host.c_str(), port.c_str(), &hints, &found); r != 0)
    throw std::runtime_error("--serve " + where + ": " + gai_strerror(r));
  std::string why = "no address";
  for (addrinfo* ai = found; ai && listen_fd_ < 0; ai = ai->ai_next) {
    const int fd = socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) continue;
    const int one = 1;
    // A restarted anticipator gets its port back while the old connections sit in TIME_WAIT.
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (ai->ai_family == AF_INET6) setsockopt(fd, IPPROTO_IPV6, IPV6_V6ONLY, &one, sizeof one);
    if (bind(fd, ai->ai_addr, ai->ai_addrlen) == 0 && listen(fd, 16) == 0) {
      listen_fd_ = fd;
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
  if (listen_fd_ < 0) throw std::runtime_error("--serve " + where + ": cannot listen: " + why);
  set_nonblocking(listen_fd_);
  if (pipe2(wake_, O_NONBLOCK | O_CLOEXEC) != 0) {
    close(listen_fd_);
    throw std::runtime_error("--serve: pipe: " + std::string(std::strerror(errno)));
  }
  thread_ = std::thread([this] { loop(); });
}

EventServer::~EventServer() {
  stop_ = true;
  [[maybe_unused]] const ssize_t w = write(wake_[1], "x", 1);
  if (thread_.joinable()) thread_.join();
  close(listen_fd_);
  close(wake_[0]);
  close(wake_[1]);
}

void EventServer::publish(const std::string& json, bool retain) {
  auto msg = std::make_shared<const std::string>("data: " + json + "\n\n");
  {
    std::lock_guard<std::mutex> lock(shared_->mutex);
    ++shared_->stats.published;
    if (retain) shared_->retained = msg;
    for (auto& [fd, q] : shared_->queues) {
      if (q.size() >= options_.queue_events) {
        q.pop_front();
        ++shared_->stats.dropped;
      }
      q.push_back(msg);
    }
  }
  // A full pipe already means "wake up": the write may fail, nothing is lost.
  [[maybe_unused]] const ssize_t w = write(wake_[1], "x", 1);
}

ServerStats EventServer::stats() const {
  std::lock_guard<std::mutex> lock(shared_->mutex);
  ServerStats s = shared_->stats;
  s.clients = shared_->queues.size();
  return s;
}

void EventServer::loop() {
  std::map<int, Client> clients;
  auto count = [&](std::uint64_t ServerStats::*field) {
    std::lock_guard<std::mutex> lock(shared_->mutex);
    ++(shared_->stats.*field);
  };
  auto drop = [&](int fd) {
    {
      std::lock_guard<std::mutex> lock(shared_->mutex);
      shared_->queues.erase(fd);
    }
    close(fd);
    clients.erase(fd);
  };
  auto answer = [&](Client& c, std::string bytes, std::uint64_t ServerStats::*field) {
    c.out = std::move(bytes);
    c.out_off = 0;
    c.close_after_write = true;
    count(field);
  };
  // A whole request in c.in: the request line decides; headers are not needed.
  auto handle = [&](Client& c) {
    const auto eol = c.in.find("\r\n");
    const std::string line = c.in.substr(0, eol);
    const auto sp1 = line.find(' ');
    const auto sp2 = sp1 == std::string::npos ? sp1 : line.find(' ', sp1 + 1);
    if (sp2 == std::string::npos || line.compare(sp2 + 1, 5, "HTTP/") != 0)
      return answer(c, response("400 Bad Request", "text/plain", "bad request\n"),
                    &ServerStats::bad_request);
    const std::string method = line.substr(0, sp1);
    std::string path = line.substr(sp1 + 1, sp2 - sp1 - 1);
    path = path.substr(0, path.find('?'));
    if (method != "GET")
      return answer(
          c, response("405 Method Not Allowed", "text/plain", "only GET\n", "Allow: GET\r\n"),
          &ServerStats::bad_method);
    if (path == "/")
      return answer(c, response("200 OK", "text/html; charset=utf-8", page_), &ServerStats::pages);
    if (path != "/events")
      return answer(c, response("404 Not Found", "text/plain", "not found: / and /events\n"),
                    &ServerStats::not_found);
    c.streaming = true;
    c.out =
        "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\n"
        "Connection: keep-alive\r\n\r\nretry: " +
        std::to_string(options_.retry_ms) + "\n\n";
    c.out_off = 0;
    std::lock_guard<std::mutex> lock(shared_->mutex);
    ++shared_->stats.streams;
    auto& q = shared_->queues[c.fd];
    if (shared_->retained) q.push_back(shared_->retained);
  };

  std::vector<pollfd> fds;
  while (!stop_) {
    fds.clear();
    fds.push_back({wake_[0], POLLIN, 0});
    fds.push_back({listen_fd_, POLLIN, 0});
    {
      std::lock_guard<std::mutex> lock(shared_->mutex);
      for (auto& [fd, c] : clients) {
        short ev = POLLIN;  // a request, or (streaming) the browser closing
        const auto q = shared_->queues.find(fd);
        if (c.out_off < c.out.size() || (q != shared_->queues.end() && !q->second.empty()))
          ev |= POLLOUT;
        fds.push_back({fd, ev, 0});
      }
    }
    if (poll(fds.data(), fds.size(), 200) < 0 && errno != EINTR) break;
    char sink[256];
    while (read(wake_[0], sink, sizeof sink) > 0) {
    }
    if (fds[1].revents & POLLIN) {
      for (;;) {
        const int fd = accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) break;
        count(&ServerStats::connections);
        if (clients.size() >= options_.max_clients) {
          const std::string busy = response("503 Service Unavailable", "text/plain", "busy\n");
          [[maybe_unused]] const ssize_t w = send(fd, busy.data(), busy.size(), MSG_NOSIGNAL);
          close(fd);
          count(&ServerStats::bad_request);
          continue;
        }
        Client c;
        c.fd = fd;
        c.deadline_ms = now_ms() + static_cast<std::uint64_t>(options_.request_timeout_ms);
        clients.emplace(fd, std::move(c));
      }
    }
    const std::uint64_t now = now_ms();
    for (std::size_t i = 2; i < fds.size(); ++i) {
      const auto it = clients.find(fds[i].fd);
      if (it == clients.end()) continue;
      Client& c = it->second;
      if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) {
        char buf[2048];
        const ssize_t r = recv(c.fd, buf, sizeof buf, 0);
        if (r == 0 || (r < 0 && errno != EAGAIN && errno != EINTR)) {
          drop(c.fd);  // the browser went away
          continue;
        }
        if (r > 0 && !c.streaming && !c.close_after_write) {
          c.in.append(buf, static_cast<std::size_t>(r));
          if (c.in.find("\r\n\r\n") != std::string::npos)
            handle(c);
          else if (c.in.size() > options_.max_request_bytes)
            answer(c, response("431 Request Header Fields Too Large", "text/plain", "too large\n"),
                   &ServerStats::bad_request);
        }
      }
      if (!c.streaming && !c.close_after_write && now > c.deadline_ms) {
        count(&ServerStats::bad_request);  // a request that never came whole
        drop(c.fd);
        continue;
      }
      if (c.streaming && c.out.size() - c.out_off < kOutBytes) {
        std::lock_guard<std::mutex> lock(shared_->mutex);
        auto& q = shared_->queues[c.fd];
        c.out.erase(0, c.out_off);
        c.out_off = 0;
        while (!q.empty() && c.out.size() < kOutBytes) {
          c.out += *q.front();
          q.pop_front();
        }
      }
      while (c.out_off < c.out.size()) {
        const ssize_t w =
            send(c.fd, c.out.data() + c.out_off, c.out.size() - c.out_off, MSG_NOSIGNAL);
        if (w < 0) break;
        c.out_off += static_cast<std::size_t>(w);
      }
      if (c.out_off < c.out.size() && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        drop(c.fd);
        continue;
      }
      if (c.out_off == c.out.size() && c.close_after_write) drop(c.fd);
    }
  }
  for (auto& [fd, c] : clients) close(fd);
  std::lock_guard<std::mutex> lock(shared_->mutex);
  shared_->queues.clear();
}

}  // namespace takens::sinks
