// SPDX-License-Identifier: Apache-2.0
// The live view's HTTP server (takens/sinks/event_server.hpp) over loopback: the two paths, the
// methods, what it binds, the bounded per-client queue and its dropped-events counter, clients that
// vanish, stall or come too many. Every socket here is on 127.0.0.x.
#include "takens/sinks/event_server.hpp"
#include "takens/sinks/web_page.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

using takens::sinks::EventServer;
using takens::sinks::ServerSettings;
using namespace std::chrono_literals;

namespace {

// A TCP connection to ip:port, -1 when refused.
int dial(const char* ip, std::uint16_t port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  inet_pton(AF_INET, ip, &a.sin_addr);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

// Reads until the peer closes, `until` appears, or the time-out.
std::string read_from(int fd, std::chrono::milliseconds timeout, const std::string& until = "") {
  std::string got;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (!until.empty() && got.find(until) != std::string::npos) break;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
    char buf[65536];
    const ssize_t r = read(fd, buf, sizeof buf);
    if (r <= 0) break;
    got.append(buf, static_cast<std::size_t>(r));
  }
  return got;
}

// One request, the whole response (the server closes after every non-stream answer).
std::string request(std::uint16_t port, const std::string& raw) {
  const int fd = dial("127.0.0.1", port);
  if (fd < 0) return "refused";
  EXPECT_EQ(write(fd, raw.data(), raw.size()), static_cast<ssize_t>(raw.size()));
  std::string r = read_from(fd, 5s);
  close(fd);
  return r;
}

std::string get(std::uint16_t port, const std::string& path) {
  return request(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
}

bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 3s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return pred();
}

}  // namespace

TEST(EventServer, ServesThePageAtTheRoot) {
  EventServer server(ServerSettings{}, std::string(takens::sinks::web_page()));
  ASSERT_NE(server.port(), 0);
  const std::string r = get(server.port(), "/");
  EXPECT_EQ(r.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << r.substr(0, 200);
  EXPECT_NE(r.find("Content-Type: text/html; charset=utf-8\r\n"), std::string::npos);
  const auto body = r.substr(r.find("\r\n\r\n") + 4);
  EXPECT_EQ(body, std::string(takens::sinks::web_page()));
  // The page is whole: its style and script inline, nothing to fetch from anywhere.
  EXPECT_NE(body.find("<canvas id=\"plot\">"), std::string::npos);
  EXPECT_NE(body.find("new EventSource(\"/events\")"), std::string::npos);
  EXPECT_EQ(body.find("src="), std::string::npos);
  EXPECT_EQ(body.find("href="), std::string::npos);
  EXPECT_EQ(body.find("http://"), std::string::npos);
  EXPECT_EQ(body.find("https://"), std::string::npos);
  EXPECT_EQ(get(server.port(), "/?from=bookmark").rfind("HTTP/1.1 200 OK\r\n", 0), 0u);
  EXPECT_EQ(server.stats().pages, 2u);
}

TEST(EventServer, ServesOnlyTwoPathsAndOnlyGet) {
  EventServer server(ServerSettings{}, "<p>page</p>");
  const auto p = server.port();
  for (const char* path : {"/index.html", "/events/x", "/app.js", "//", "/../etc/passwd"})
    EXPECT_EQ(get(p, path).rfind("HTTP/1.1 404 Not Found\r\n", 0), 0u) << path;
  for (const char* method : {"POST", "HEAD", "PUT", "DELETE", "OPTIONS", "get"}) {
    const std::string r = request(p, std::string(method) + " / HTTP/1.1\r\n\r\n");
    EXPECT_EQ(r.rfind("HTTP/1.1 405 Method Not Allowed\r\n", 0), 0u) << method << ": " << r;
    EXPECT_NE(r.find("Allow: GET\r\n"), std::string::npos) << method;
  }
  EXPECT_EQ(request(p, "POST /events HTTP/1.1\r\n\r\n").rfind("HTTP/1.1 405", 0), 0u);
  // A request line of one word: closed without an answer.
  EXPECT_EQ(request(p, "hello\r\n\r\n"), "");
  EXPECT_EQ(request(p, "GET /\r\n\r\n").rfind("HTTP/1.1 400 Bad Request\r\n", 0), 0u);
  EXPECT_EQ(request(p, "GET / SMTP/1.0\r\n\r\n").rfind("HTTP/1.1 400", 0), 0u);
  // More than max_request_bytes: 414 while still in the request line, 431 in the headers.
  EXPECT_EQ(request(p, "GET /" + std::string(9000, 'a')).rfind("HTTP/1.1 414", 0), 0u);
  EXPECT_EQ(request(p, "GET / HTTP/1.1\r\nX-Pad: " + std::string(9000, 'a') + "\r\n\r\n")
                .rfind("HTTP/1.1 431", 0),
            0u);
  // The malformed and the too large are refused before a request exists, and counted when their
  // connection is cleaned up, an instant after the answer.
  EXPECT_TRUE(wait_until([&] { return server.stats().bad_request == 5; }));
  const auto s = server.stats();
  EXPECT_EQ(s.not_found, 5u);
  EXPECT_EQ(s.bad_method, 7u);
  EXPECT_EQ(s.bad_request, 5u);
  EXPECT_EQ(s.pages, 0u);
  EXPECT_EQ(s.streams, 0u);
}

TEST(EventServer, EventsAreServerSentEventsOneDataLineEach) {
  EventServer server(ServerSettings{}, "page");
  server.publish(R"({"type":"devices","n":1})", true);  // retained: sent to later streams first
  server.publish(R"({"type":"forecast","t_s":0})");     // before any stream: nobody gets it
  const int fd = dial("127.0.0.1", server.port());
  ASSERT_GE(fd, 0);
  const std::string req = "GET /events HTTP/1.1\r\nAccept: text/event-stream\r\n\r\n";
  ASSERT_EQ(write(fd, req.data(), req.size()), static_cast<ssize_t>(req.size()));
  std::string got = read_from(fd, 3s, "\"n\":1}\n\n");
  EXPECT_EQ(got.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << got;
  EXPECT_NE(got.find("Content-Type: text/event-stream\r\n"), std::string::npos) << got;
  EXPECT_NE(got.find("\r\n\r\nretry: 1000\n\n"), std::string::npos) << got;
  EXPECT_NE(got.find("data: {\"type\":\"devices\",\"n\":1}\n\n"), std::string::npos) << got;
  ASSERT_TRUE(wait_until([&] { return server.stats().clients == 1; }));
  for (int i = 1; i <= 3; ++i)
    server.publish("{\"type\":\"forecast\",\"t_s\":" + std::to_string(i) + "}");
  got = read_from(fd, 3s, "\"t_s\":3}\n\n");
  EXPECT_EQ(got,
            "data: {\"type\":\"forecast\",\"t_s\":1}\n\ndata: {\"type\":\"forecast\",\"t_s\":2}\n\n"
            "data: {\"type\":\"forecast\",\"t_s\":3}\n\n");
  close(fd);
  // A browser that goes away is forgotten; publishing goes on.
  EXPECT_TRUE(wait_until([&] { return server.stats().clients == 0; }));
  server.publish("{}");
  const auto s = server.stats();
  EXPECT_EQ(s.streams, 1u);
  EXPECT_EQ(s.published, 6u);
  EXPECT_EQ(s.dropped, 0u);
}

TEST(EventServer, BindsOnlyTheAddressGiven) {
  EventServer server(ServerSettings{}, "page");  // the default: 127.0.0.1
  EXPECT_EQ(server.host(), "127.0.0.1");
  const int fd = dial("127.0.0.1", server.port());
  EXPECT_GE(fd, 0);
  if (fd >= 0) close(fd);
  // Another loopback address of this machine: not listened on.
  EXPECT_EQ(dial("127.0.0.2", server.port()), -1);
  ServerSettings o;
  o.host = "127.0.0.2";
  EventServer other(o, "page");
  EXPECT_EQ(dial("127.0.0.1", other.port()), -1);
  EXPECT_EQ(get(other.port(), "/"), "refused");
  const int fd2 = dial("127.0.0.2", other.port());
  EXPECT_GE(fd2, 0);
  if (fd2 >= 0) close(fd2);
  // A port in use is an error naming the address.
  ServerSettings taken;
  taken.port = server.port();
  try {
    EventServer twice(taken, "page");
    ADD_FAILURE() << "bound a port in use";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(server.port()) +
                                         ": cannot listen: Address already in use"),
              std::string::npos)
        << e.what();
  }
  ServerSettings none;
  none.host = "";
  EXPECT_THROW(EventServer(none, "page"), std::runtime_error);
  ServerSettings bogus;
  bogus.host = "no.such.host.invalid";
  EXPECT_THROW(EventServer(bogus, "page"), std::runtime_error);
}

TEST(EventServer, HostPortParsing) {
  std::string h;
  std::uint16_t p = 1;
  takens::sinks::parse_host_port("127.0.0.1:8080", h, p);
  EXPECT_EQ(h, "127.0.0.1");
  EXPECT_EQ(p, 8080);
  takens::sinks::parse_host_port("[::1]:0", h, p);
  EXPECT_EQ(h, "::1");
  EXPECT_EQ(p, 0);
  takens::sinks::parse_host_port("localhost:65535", h, p);
  EXPECT_EQ(h, "localhost");
  EXPECT_EQ(p, 65535);
  for (const char* bad : {"8080", ":8080", "127.0.0.1:", "::1:80", "[::1]80", "host:65536",
                          "host:http", "host:-1", "host:123456"})
    EXPECT_THROW(takens::sinks::parse_host_port(bad, h, p), std::invalid_argument) << bad;
}

TEST(EventServer, ASlowBrowserNeverSlowsThePublisherAndItsDropsAreCounted) {
  ServerSettings o;
  o.queue_events = 8;
  EventServer server(o, "page");
  // The slow browser: asks for the stream and never reads it.
  const int slow = dial("127.0.0.1", server.port());
  ASSERT_GE(slow, 0);
  const std::string req = "GET /events HTTP/1.1\r\n\r\n";
  ASSERT_EQ(write(slow, req.data(), req.size()), static_cast<ssize_t>(req.size()));
  // A browser that keeps up, alongside.
  const int fast = dial("127.0.0.1", server.port());
  ASSERT_GE(fast, 0);
  ASSERT_EQ(write(fast, req.data(), req.size()), static_cast<ssize_t>(req.size()));
  ASSERT_TRUE(wait_until([&] { return server.stats().clients == 2; }));
  std::atomic<bool> last_seen{false};
  std::thread reader([&] {
    std::string tail;
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fast, POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      char buf[65536];
      const ssize_t r = read(fast, buf, sizeof buf);
      if (r <= 0) break;
      tail.append(buf, static_cast<std::size_t>(r));
      if (tail.find("\"last\":true") != std::string::npos) {
        last_seen = true;
        break;
      }
      if (tail.size() > 64) tail.erase(0, tail.size() - 64);
    }
  });
  // 4000 events of 4 KB (16 MB): far more than the slow socket's buffers hold.
  const std::string filler(4000, 'x');
  double worst_us = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 4000; ++i) {
    const auto a = std::chrono::steady_clock::now();
    server.publish("{\"i\":" + std::to_string(i) + ",\"pad\":\"" + filler + "\"}");
    worst_us = std::max(
        worst_us,
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - a).count());
  }
  server.publish("{\"last\":true}");
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  reader.join();
  const auto s = server.stats();
  std::printf("[ figures  ] 4001 publishes in %.1f ms (worst %.0f us); %llu events dropped\n",
              total_ms, worst_us, static_cast<unsigned long long>(s.dropped));
  EXPECT_EQ(s.published, 4001u);
  EXPECT_GT(s.dropped, 0u) << "the slow browser's queue should have overflowed";
  // Counted per client: the one that keeps up may lose some too while this loop outruns the
  // server's thread, but never more than everything.
  EXPECT_LE(s.dropped, 2 * s.published);
  // publish() only queues: 4001 of them take well under a second even on a loaded machine.
  EXPECT_LT(total_ms, 2000.0);
  EXPECT_TRUE(last_seen) << "the browser that keeps up did not get the newest event";
  EXPECT_EQ(s.clients, 2u);  // the slow one is still served, just behind
  close(slow);
  close(fast);
  EXPECT_TRUE(wait_until([&] { return server.stats().clients == 0; }));
}

TEST(EventServer, StalledAndSurplusConnectionsAreRefused) {
  ServerSettings o;
  o.max_clients = 2;
  o.request_timeout_ms = 200;
  EventServer server(o, "page");
  // A connection that never sends its request is closed after the time-out.
  const int idle = dial("127.0.0.1", server.port());
  ASSERT_GE(idle, 0);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(read_from(idle, 3s), "");  // closed without an answer
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  close(idle);
  // Two streams open: a third connection gets 503.
  const std::string req = "GET /events HTTP/1.1\r\n\r\n";
  const int a = dial("127.0.0.1", server.port()), b = dial("127.0.0.1", server.port());
  ASSERT_GE(a, 0);
  ASSERT_GE(b, 0);
  ASSERT_EQ(write(a, req.data(), req.size()), static_cast<ssize_t>(req.size()));
  ASSERT_EQ(write(b, req.data(), req.size()), static_cast<ssize_t>(req.size()));
  ASSERT_TRUE(wait_until([&] { return server.stats().clients == 2; }));
  EXPECT_EQ(get(server.port(), "/").rfind("HTTP/1.1 503", 0), 0u);
  close(a);
  close(b);
  ASSERT_TRUE(wait_until([&] { return server.stats().clients == 0; }));
  EXPECT_EQ(get(server.port(), "/").rfind("HTTP/1.1 200", 0), 0u);
  EXPECT_EQ(server.stats().bad_request, 2u);  // the time-out and the 503
}

// The stop (anticipate ending) comes while a stream still has events queued: a loaded machine's
// server thread may not have sent the last forecasts yet. They are sent before the stream ends,
// not dropped: 2000 events of 4 KB (8 MB, more than the sockets' buffers hold) queued for a
// browser that reads only once the stop has begun all reach it.
TEST(EventServer, EventsQueuedAtTheStopAreSentBeforeTheStreamEnds) {
  ServerSettings o;
  o.queue_events = 2000;
  auto server = std::make_unique<EventServer>(o, "page");
  const int fd = dial("127.0.0.1", server->port());
  ASSERT_GE(fd, 0);
  const std::string req = "GET /events HTTP/1.1\r\n\r\n";
  ASSERT_EQ(write(fd, req.data(), req.size()), static_cast<ssize_t>(req.size()));
  read_from(fd, 3s, "retry: 1000\n\n");
  ASSERT_TRUE(wait_until([&] { return server->stats().clients == 1; }));
  const std::string filler(4000, 'x');
  for (int i = 0; i < 2000; ++i)
    server->publish("{\"i\":" + std::to_string(i) + ",\"pad\":\"" + filler + "\"}");
  EXPECT_EQ(server->stats().dropped, 0u);
  std::thread stop([&] { server.reset(); });
  const std::string got = read_from(fd, 30s);  // until the server closes the stream
  stop.join();
  close(fd);
  std::size_t events = 0;
  for (auto p = got.find("data: {\"i\":"); p != std::string::npos;
       p = got.find("data: {\"i\":", p + 1))
    ++events;
  EXPECT_EQ(events, 2000u);
  EXPECT_NE(got.find("data: {\"i\":1999,"), std::string::npos) << "the last event was not sent";
}
