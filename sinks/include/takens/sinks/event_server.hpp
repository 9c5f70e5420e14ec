// SPDX-License-Identifier: Apache-2.0
// The live view's HTTP/1.1 server, on GNU libmicrohttpd: GET / is the page (web_page.hpp,
// compiled in), GET /events a Server-Sent Events stream (text/event-stream) with one `data: {JSON}`
// line per published event. Nothing else: any other path is 404, any other method 405; every
// answer but the stream closes its connection.
//
// Threads: libmicrohttpd's one polling thread does all the socket work, and a second, small one
// notices browsers that closed an idle stream. publish() (the anticipator's thread) only appends
// the event to each stream's queue under a mutex and resumes the streams that were waiting: it
// never writes to a socket, so a slow or vanished browser cannot slow the caller. Each stream's
// queue is bounded (`queue_events`); when it is full the oldest queued event is dropped and
// counted (stats().dropped), so a browser that falls behind sees the newest.
// Binds exactly the host given (an IPv4 or IPv6 address, or a name resolving to one); the default
// everywhere in Takens is 127.0.0.1, and all interfaces only when asked (0.0.0.0 or ::).
//
// Cost: two threads; per stream at most `queue_events` queued strings (shared between streams)
// and a 64 KB send block; at most `max_clients` requests answered at once (more get 503) and
// twice that many connections open (more are closed at once).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace takens::sinks {

struct ServerSettings {
  std::string host = "127.0.0.1";
  std::uint16_t port = 0;          // 0: any free port (see EventServer::port())
  std::size_t queue_events = 256;  // per client, about 2.5 s at 100 forecasts/s
  std::size_t max_clients = 16;    // requests answered at once, page and streams together
  int request_timeout_ms = 5000;   // a request must arrive whole within this (whole seconds, >= 1)
  std::size_t max_request_bytes = 8192;  // request line and headers (more: 414 or 431)
  int retry_ms = 1000;                   // the EventSource reconnection delay sent to browsers
};

struct ServerStats {
  std::uint64_t connections = 0;  // accepted
  std::uint64_t pages = 0;        // 200 for /
  std::uint64_t streams = 0;      // 200 for /events
  std::uint64_t not_found = 0;    // 404
  std::uint64_t bad_method = 0;   // 405
  // 400, 414, 431 and 503 answers, time-outs, and connections closed before a request came whole
  std::uint64_t bad_request = 0;
  std::uint64_t published = 0;  // events given to publish()
  std::uint64_t dropped = 0;    // events dropped from full client queues (per client)
  std::size_t clients = 0;      // /events streams open now
};

// "HOST:PORT" ("127.0.0.1:8080", "[::1]:8080", "localhost:0"). Throws std::invalid_argument with a
// message naming the text.
void parse_host_port(const std::string& text, std::string& host, std::uint16_t& port);

class EventServer {
 public:
  // Binds and listens, then starts the threads. Throws std::runtime_error (with the address and
  // the system's reason) when the address cannot be bound.
  EventServer(const ServerSettings& options, std::string page_html);
  // Stops the threads and closes every connection; the events still queued for a stream are
  // sent first (for at most 2 s in all, so a browser that does not read cannot hold it up).
  ~EventServer();
  EventServer(const EventServer&) = delete;
  EventServer& operator=(const EventServer&) = delete;

  std::uint16_t port() const { return port_; }
  const std::string& host() const { return options_.host; }

  // Queues `json` (one line, no newline) for every open stream. `retain`: also keep it and send
  // it first to every stream that opens later (the devices' state).
  void publish(const std::string& json, bool retain = false);
  ServerStats stats() const;

 private:
  struct Impl;  // libmicrohttpd's daemon and the streams (event_server.cpp)
  ServerSettings options_;
  std::uint16_t port_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace takens::sinks
