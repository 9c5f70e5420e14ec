// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/session.hpp"

#include "takens/drivers/proto/suit_sites.hpp"
#include "takens/drivers/proto/witmotion.hpp"
#include "takens/drivers/proto/xbus.hpp"
#include "takens/drivers/proto/xbus_config.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace takens::drivers {

using namespace std::chrono_literals;

std::uint64_t host_now_us() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

// --- a device ----------------------------------------------------------------------------

Device::Device(const DeviceSpec& spec, Session& session)
    : spec_(spec), session_(session), source_(spec.protocol) {
  source_.set_rate_hz(session.settings_.rate_hz);
}

Device::~Device() {
  stop();
}

bool Device::cancelled() const {
  return stop_ || (session_.settings_.cancel && session_.settings_.cancel->load());
}

std::optional<std::string> Device::identity() const {
  std::string s;
  if (first_identity_.known()) s = first_identity_.text();
  if (!hub_serial_.first().empty())
    s += (s.empty() ? "" : ", ") + ("suit hub serial " + hub_serial_.first());
  if (!device_id_.first().empty())
    s += (s.empty() ? "" : ", ") + ("MTi DeviceID " + device_id_.first());
  if (s.empty()) return std::nullopt;
  return s;
}

bool Device::try_open(std::string& why) {
  link_.close();
  auto l = Link::open(spec_);
  if (!l) {
    why = l.error().message;
    return false;
  }
  if (!have_first_identity_) {
    first_identity_ = l->identity();
    have_first_identity_ = true;
  } else if (!same_device(first_identity_, l->identity())) {
    ++counters_.other_device;
    why = "another device is at " + spec_.path + " (" + l->identity().text() + "; was " +
          first_identity_.text() + "): not resumed";
    return false;
  }
  link_ = std::move(*l);
  if (link_.hid_layout()) source_.set_hid_layout(*link_.hid_layout());
  const bool opened = !link_.is_serial()                  ? true
                      : spec_.protocol == Protocol::kXbus ? open_xbus(why)
                      : spec_.protocol == Protocol::kWitmotion && session_.settings_.configure
                          ? configure_witmotion(why)
                          : true;
  if (!opened) {
    link_.close();
    return false;
  }
  source_.renew();
  counters_.connected = true;
  return true;
}

bool Device::configure_witmotion(std::string& why) {
  std::vector<witmotion::Command> cmds = {
      witmotion::unlock(),
      witmotion::set_output_content(witmotion::kContentTime | witmotion::kContentAcceleration)};
  if (auto r = witmotion::set_output_rate(session_.settings_.rate_hz)) cmds.push_back(*r);
  for (const auto& c : cmds)
    if (auto w = link_.write(c, 200ms); !w) {
      why = w.error().message;
      return false;
    }
  return true;
}

// At every opening of an MTi: GoToConfig -> ReqDID -> [SetOutputConfiguration] ->
// GoToMeasurement. The DeviceID tells it from another MTi at the same name; MTData2 that comes
// before GoToConfig is acknowledged is not recorded (the opening's flush drops older bytes too).
bool Device::open_xbus(std::string& why) {
  const bool full = session_.settings_.configure;
  const double rate = session_.settings_.rate_hz;
  xbus::ConfiguratorSettings settings =
      full ? xbus::acceleration_settings(static_cast<std::uint16_t>(rate))
           : xbus::identify_settings();
  settings.request_device_id = true;
  if (!full) {  // a stream that never answers (a replayed capture) costs 0.6 s at the opening
    settings.timeout_ms = 200;
    settings.max_retries = 2;
  }
  xbus::Configurator cfg(settings);
  xbus::Decoder dec;
  auto now_ms = [] { return host_now_us() / 1000; };
  cfg.start(now_ms());
  std::array<std::uint8_t, 512> buf{};
  using State = xbus::Configurator::State;
  while (cfg.state() != State::kDone && cfg.state() != State::kFailed && !cancelled()) {
    if (const auto tx = cfg.poll(now_ms()); !tx.empty())
      if (auto w = link_.write(tx, 200ms); !w) {
        why = w.error().message;
        return false;
      }
    auto n = link_.read(buf, 20ms);
    if (!n) {
      why = n.error().message;
      return false;
    }
    std::span<const std::uint8_t> in(buf.data(), *n);
    while (auto m = dec.next(in)) cfg.on_message(*m, now_ms());
  }
  using Failure = xbus::Configurator::Failure;
  // Not configuring, an MTi that never acknowledges GoToConfig is left as it streams: it simply
  // gives no DeviceID.
  const bool unanswered = !full && cfg.state() == State::kFailed &&
                          cfg.failure() == Failure::kTimeout && !cfg.config_acknowledged();
  if (cfg.state() != State::kDone && !unanswered) {
    why = cancelled()                          ? "cancelled"
          : cfg.failure() == Failure::kTimeout ? "Xbus configuration: no acknowledgement (time-out)"
          : cfg.failure() == Failure::kDeviceError
              ? "Xbus configuration: device error " + std::to_string(cfg.device_error())
              : "Xbus configuration failed";
    return false;
  }
  std::string id;
  if (cfg.device_id()) id = xbus::device_id_text(*cfg.device_id()).data();
  using Verdict = IdentityCheck::Verdict;
  if (const auto v = device_id_.check(id); v == Verdict::kOther || v == Verdict::kUnproven) {
    ++counters_.other_device;
    why = v == Verdict::kUnproven
              ? "the device at " + spec_.path + " gives no DeviceID (the MTi was " +
                    device_id_.first() + "): not resumed"
              : "another MTi (DeviceID " + id + ", was " + device_id_.first() + ") is at " +
                    spec_.path + ": not resumed";
    return false;
  }
  if (full)
    session_.post_event(spec_.text + ": configured (Xbus: PacketCounter, SampleTimeFine, " +
                        "Acceleration at " + std::to_string(static_cast<int>(rate)) +
                        " Hz acknowledged; " + std::to_string(cfg.retries()) + " re-sends" +
                        (id.empty() ? "; no DeviceID" : "; DeviceID " + id) + ")");
  return true;
}

Outcome Device::open_first() {
  std::string why;
  auto fail = [&](const std::string& what) {
    return Error{Errc::kIo, 0, spec_.text + ": " + what};
  };
  if (!try_open(why)) return fail(why);
  if (spec_.protocol == Protocol::kSuit) {
    // The hub names its sensors in every batch: read until the first one (its samples are kept).
    const std::uint64_t deadline =
        host_now_us() + session_.settings_.discovery_timeout_ms * 1000ull;
    std::array<std::uint8_t, 4096> buf{};
    while (source_.hub_site_ids().empty() && host_now_us() < deadline && !cancelled()) {
      auto n = link_.read(buf, 50ms);
      if (!n) return fail(n.error().message);
      handle(std::span<const std::uint8_t>(buf.data(), *n), host_now_us());
    }
    if (source_.hub_site_ids().empty())
      return fail("no sample batch from the suit hub within " +
                  std::to_string(session_.settings_.discovery_timeout_ms) + " ms");
    if (!spec_.sites.empty() && spec_.sites.size() != source_.hub_site_ids().size())
      return fail(std::to_string(spec_.sites.size()) + " site names for a hub with " +
                  std::to_string(source_.hub_site_ids().size()) + " accelerometers");
  }
  return Ok{};
}

void Device::start() {
  thread_ = std::thread([this] { loop(); });
}

void Device::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void Device::wait_ms(std::uint32_t ms) {
  for (std::uint32_t w = 0; w < ms && !stop_; w += 10) std::this_thread::sleep_for(10ms);
}

void Device::handle(std::span<const std::uint8_t> bytes, std::uint64_t arrival_us) {
  counters_.bytes += bytes.size();
  source_.feed(bytes, arrival_us, decoded_);
  if (const auto why = source_.take_refusal()) {
    session_.refuse(spec_.text + ": " + *why);
    session_.post_event(spec_.text + ": " + *why + "; device given up");
    link_.close();
    counters_.connected = false;
    stop_ = true;  // a configuration error, not an outage: no reconnection
  }
  if (const auto serial = source_.take_identity()) {
    const auto v = hub_serial_.check(*serial);
    // An Identity with no serial after one with a serial is not this hub either.
    if (v == IdentityCheck::Verdict::kOther || v == IdentityCheck::Verdict::kUnproven) {
      // Another hub answers at this name: what it sent is not this device's. It is let go, and
      // after the next reopening nothing is taken until the hub's Identity says it is this one.
      ++counters_.other_device;
      session_.post_event(spec_.text + ": another suit hub (" +
                          (serial->empty() ? "no serial" : "serial " + *serial) + ", was " +
                          hub_serial_.first() + ") is at " + spec_.path + ": not resumed");
      awaiting_identity_ = true;
      counters_.foreign_samples += decoded_.size();
      decoded_.clear();
      link_.close();
      counters_.connected = false;
      return;
    }
    if (v == IdentityCheck::Verdict::kSame) awaiting_identity_ = false;
  }
  if (awaiting_identity_) {
    counters_.foreign_samples += decoded_.size();
    decoded_.clear();
    return;
  }
  release(false);
  counters_.checksum_errors = source_.checksum_errors();
  counters_.bytes_skipped = source_.bytes_skipped();
  counters_.sequence_gaps = source_.sequence_gaps();
  const DecodeDrops d = source_.drops();
  counters_.bad_size_items = d.bad_size_items;
  counters_.non_finite_items = d.non_finite_items;
  counters_.cut_off_messages = d.cut_off_messages;
  counters_.unknown_packets = d.unknown_packets;
  counters_.out_of_range_values = d.out_of_range_values;
}

// The decoded samples through their sensor's clock, into the session's queue.
void Device::release(bool finish) {
  if (clocks_.size() != sensors()) {
    const auto period = static_cast<std::uint64_t>(std::llround(1e6 / session_.settings_.rate_hz));
    clocks_.assign(sensors(), DeviceClock(period, session_.settings_.max_latency_us / 2));
  }
  for (const auto& d : decoded_) {
    if (d.sensor >= clocks_.size()) continue;
    released_.clear();
    clocks_[d.sensor].push(d.sample, released_);
    for (const auto& s : released_) {
      ++counters_.samples;
      session_.post(base_ + d.sensor, s);
    }
  }
  decoded_.clear();
  if (!finish) return;
  // Samples held while a re-based clock settles were received too: anchored on what came.
  for (std::size_t k = 0; k < clocks_.size(); ++k) {
    released_.clear();
    clocks_[k].finish(released_);
    for (const auto& s : released_) {
      ++counters_.samples;
      session_.post(base_ + k, s);
    }
  }
}

void Device::loop() {
  std::array<std::uint8_t, 4096> buf{};
  ReconnectPolicy policy(session_.settings_.backoff_min_ms, session_.settings_.backoff_max_ms);
  std::string last_why;  // of the outage's last failed attempt: a new reason is reported too
  while (!stop_) {
    if (!link_.is_open()) {
      std::string why;
      if (try_open(why)) {
        ++counters_.reconnects;
        session_.post_event(spec_.text + ": reconnected, resuming");
        policy.on_connected();
        last_why.clear();
      } else {
        const std::uint32_t w = policy.on_failed_attempt();
        // The first failure of an outage, and each change of reason (the link is back, but
        // another device is on it), not the same message every back-off step.
        if (policy.report_failure() || why != last_why)
          session_.post_event(spec_.text + ": cannot reopen (" + why + "); retrying with back-off");
        last_why = why;
        wait_ms(w);
        continue;
      }
    }
    auto n = link_.read(buf, 50ms);
    const std::uint64_t arrival = host_now_us();
    if (!n) {
      ++counters_.disconnects;
      counters_.connected = false;
      session_.post_event(spec_.text + ": " +
                          (n.error().code == Errc::kDisconnected ? "disconnected" : "read failed") +
                          " (" + n.error().message + "); retrying with back-off");
      link_.close();
      wait_ms(policy.on_disconnect());
      continue;
    }
    if (*n > 0) handle(std::span<const std::uint8_t>(buf.data(), *n), arrival);
    if (!link_.is_open()) wait_ms(policy.on_failed_attempt());  // another hub: let go, back off
  }
  link_.close();
  release(true);
  if (const auto why = source_.refusal_at_end()) session_.refuse(spec_.text + ": " + *why);
}

// --- the session -------------------------------------------------------------------------

Result<std::unique_ptr<Session>> Session::open(const std::vector<DeviceSpec>& specs,
                                               const SessionSettings& settings) {
  auto bad = [](const std::string& what) { return Error{Errc::kInvalidArgument, 0, what}; };
  if (specs.empty()) return bad("no device given");
  if (const std::string twice = repeated_device(specs); !twice.empty()) return bad(twice);
  if (!(settings.rate_hz > 0) || settings.rate_hz > kMaxRateHz)
    return bad("--rate: expected a rate in Hz, 0 < rate <= " +
               std::to_string(static_cast<int>(kMaxRateHz)));
  std::unique_ptr<Session> s(new Session(settings));
  // The session starts now: each port is flushed at its opening, and what a device sends later
  // from before now (its own backlog) is stale (the assembler drops it, counted).
  const std::uint64_t start_us = host_now_us();
  for (const auto& spec : specs) {
    s->devices_.push_back(std::make_unique<Device>(spec, *s));
    Device& d = *s->devices_.back();
    d.base_ = s->sensors_;  // a hub's first batch is queued during discovery
    if (auto r = d.open_first(); !r) return r.error();
    s->sensors_ += d.sensors();
  }
  if (s->sensors_ > kMaxSensors)
    return bad(std::to_string(s->sensors_) + " sensors: the frame assembler takes at most " +
               std::to_string(kMaxSensors));
  AssemblerSettings as;
  as.rate_hz = settings.rate_hz;
  as.sensors = s->sensors_;
  as.max_latency_us = settings.max_latency_us;
  as.start_us = start_us;
  s->assembler_.emplace(as);
  return s;
}

Session::~Session() {
  for (auto& d : devices_) d->stop();
}

std::vector<std::string> Session::site_names(
    const std::function<std::string(std::size_t)>& fallback) const {
  std::vector<std::string> out;
  for (const auto& d : devices_) {
    const auto& ids = d->hub_site_ids();
    for (std::size_t k = 0; k < d->sensors(); ++k) {
      if (k < d->spec().sites.size())
        out.push_back(d->spec().sites[k]);
      else if (!ids.empty())
        out.push_back(suit::site_name(ids[k]));
      else
        out.push_back(fallback(out.size()));
    }
  }
  return out;
}

void Session::post(std::size_t sensor, const TimedSample& s) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    queue_.push_back({sensor, s});
  }
  cv_.notify_one();
}

void Session::refuse(const std::string& why) {
  std::lock_guard<std::mutex> lk(mutex_);
  if (refusal_.empty()) refusal_ = why;
}

std::string Session::refusal() const {
  std::lock_guard<std::mutex> lk(mutex_);
  return refusal_;
}

void Session::post_event(std::string text) {
  std::lock_guard<std::mutex> lk(mutex_);
  events_.push_back(std::move(text));
}

void Session::deliver_events() {
  std::vector<std::string> ev;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    ev.swap(events_);
  }
  if (settings_.on_event)
    for (const auto& e : ev) settings_.on_event(e);
}

void Session::run(const std::function<void(const Frame&, std::uint64_t)>& on_frame,
                  const std::function<bool()>& stop, const std::function<void()>& tick) {
  for (auto& d : devices_) d->start();
  std::vector<Queued> batch;
  std::uint64_t last_arrival = 0;
  while (!stop()) {
    {
      std::unique_lock<std::mutex> lk(mutex_);
      cv_.wait_for(lk, 2ms, [&] { return !queue_.empty(); });
      batch.swap(queue_);
    }
    for (const auto& q : batch) {
      assembler_->push(q.sensor, q.sample);
      last_arrival = std::max(last_arrival, q.sample.arrival_us);
    }
    batch.clear();
    deliver_events();
    const std::uint64_t now = host_now_us();
    while (auto f = assembler_->pop(now)) on_frame(*f, last_arrival);
    if (tick) tick();
  }
  for (auto& d : devices_) d->stop();
  // Whatever arrived goes into frames: the samples still queued, then every frame that still has
  // a pending sample (its sensors that never delivered are missing).
  {
    std::lock_guard<std::mutex> lk(mutex_);
    batch.swap(queue_);
  }
  for (const auto& q : batch) {
    assembler_->push(q.sensor, q.sample);
    last_arrival = std::max(last_arrival, q.sample.arrival_us);
  }
  auto pending = [&] {
    const auto& st = assembler_->stats();
    return st.samples_in - st.samples_used - st.samples_unused - st.samples_late -
           st.queue_overflows - st.samples_stale - st.bad_sensor;
  };
  const std::uint64_t far = host_now_us() + 3600ull * 1000000;
  for (int k = 0; k < 100000 && pending() > 0; ++k)
    if (auto f = assembler_->pop(far)) on_frame(*f, last_arrival);
  deliver_events();
}

namespace {
template <class F>
std::uint64_t sum(const std::vector<std::unique_ptr<Device>>& devices, F f) {
  std::uint64_t n = 0;
  for (const auto& d : devices) n += f(d->counters());
  return n;
}
}  // namespace

std::uint64_t Session::checksum_errors() const {
  return sum(devices_, [](const DeviceCounters& c) { return c.checksum_errors.load(); });
}
std::uint64_t Session::samples() const {
  return sum(devices_, [](const DeviceCounters& c) { return c.samples.load(); });
}
std::uint64_t Session::disconnects() const {
  return sum(devices_, [](const DeviceCounters& c) { return c.disconnects.load(); });
}
std::uint64_t Session::reconnects() const {
  return sum(devices_, [](const DeviceCounters& c) { return c.reconnects.load(); });
}
std::uint64_t Session::sequence_gaps() const {
  return sum(devices_, [](const DeviceCounters& c) { return c.sequence_gaps.load(); });
}
std::uint64_t Session::other_devices() const {
  return sum(devices_, [](const DeviceCounters& c) { return c.other_device.load(); });
}

DecodeDrops Session::decode_drops() const {
  DecodeDrops d;
  d.bad_size_items = sum(devices_, [](const DeviceCounters& c) { return c.bad_size_items.load(); });
  d.non_finite_items =
      sum(devices_, [](const DeviceCounters& c) { return c.non_finite_items.load(); });
  d.cut_off_messages =
      sum(devices_, [](const DeviceCounters& c) { return c.cut_off_messages.load(); });
  d.unknown_packets =
      sum(devices_, [](const DeviceCounters& c) { return c.unknown_packets.load(); });
  d.out_of_range_values =
      sum(devices_, [](const DeviceCounters& c) { return c.out_of_range_values.load(); });
  return d;
}

std::uint64_t Session::foreign_samples() const {
  return sum(devices_, [](const DeviceCounters& c) { return c.foreign_samples.load(); });
}

}  // namespace takens::drivers
