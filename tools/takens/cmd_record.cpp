// SPDX-License-Identifier: Apache-2.0
// takens record: live devices into a Takens log, one synchronous row per frame, each row flushed.
#include "commands.hpp"
#include "live.hpp"
#include "output.hpp"

#include "takens/sim/log.hpp"
#include "takens/sim/output_file.hpp"

#include <cerrno>
#include <cstdio>
#include <ctime>

namespace takens::cli {
namespace {

struct RecordArgs {
  std::vector<std::string> specs;
  double seconds = 0;
  double rate_hz = 100;
  double max_latency_s = 0.1;
  std::string out;
  bool configure = false;
};

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Why a device's stream carries nothing that tells it from another.
const char* no_identity(drivers::Protocol p) {
  switch (p) {
    case drivers::Protocol::kWitmotion:
      return "WitMotion sends no identity";
    case drivers::Protocol::kXbus:
      return "the MTi gave no DeviceID: GoToConfig or ReqDID unanswered";
    case drivers::Protocol::kSuit:
      return "the hub sent no Identity message";
    case drivers::Protocol::kHid:
      return "HID reports carry no identity";
  }
  return "?";
}

}  // namespace

void add_record_command(CLI::App& app) {
  auto a = std::make_shared<RecordArgs>();
  CLI::App* cmd = app.add_subcommand("record", "Record live accelerometers into a log");
  cmd->add_option("SPEC", a->specs, "devices, PROTOCOL:PATH[@BAUD][=SITE] (see `takens devices`)")
      ->required();
  cmd->add_option("--seconds", a->seconds, "stop after this long (0: at Ctrl-C)")
      ->check(number_in(0, kMaxRunSeconds, "seconds"));
  cmd->add_option("--rate", a->rate_hz, "frames per second of the log")
      ->check(number_in(0, drivers::kMaxRateHz, "Hz", true))
      ->capture_default_str();
  cmd->add_option("--max-latency", a->max_latency_s,
                  "seconds a frame waits for a late sensor before it is written without it")
      ->check(number_in(0, live::kMaxLatencyS, "seconds"))
      ->capture_default_str();
  cmd->add_option("-o,--output", a->out, "the log to write")->required();
  cmd->add_flag("--configure", a->configure,
                "configure the devices at every connection (Xbus output configuration and "
                "measurement mode; WitMotion content and rate)");
  cmd->callback([a] {
    install_stop_signals();
    const auto specs = live::parse_specs(a->specs);
    // The log is never a device being read (`-o /dev/pts/N`, or a link to it).
    std::vector<std::string> device_paths;
    for (const auto& s : specs)
      if (!s.usb) device_paths.push_back(s.path);
    usage_checked("-o", [&] { sim::refuse_inputs(a->out, device_paths); });
    // Into a temporary file beside the log, renamed into place at every ending (--seconds,
    // Ctrl-C, SIGTERM, SIGHUP, a closed pipe): an old file of that name is whole until then, and
    // two recordings to one name do not interleave. An error leaves no log.
    sim::OutputFile file(a->out);
    const auto session = live::open_session(specs, a->rate_hz, a->max_latency_s, a->configure);
    sim::LogHeader h;
    h.sites = session->site_names([](std::size_t i) { return "Sensor" + std::to_string(i + 1); });
    for (std::size_t i = 0; i < h.sites.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (h.sites[i] == h.sites[j])
          throw sim::Failure("site '" + h.sites[i] + "' given to two sensors");
    h.rate_hz = a->rate_hz;
    h.model = "device";
    h.frame = "sensor";
    std::string src;
    for (const auto& s : a->specs) src += (src.empty() ? "" : " ") + s;
    h.source = src;
    h.extra = {{"recorded_utc", utc_now()},
               {"assembler", "nearest sample within half a period, missing = empty cells"}};
    sim::LogWriterSettings wo;
    wo.flush_each_row = true;
    sim::LogWriter writer(file.stream(), a->out == "-" ? "standard output" : a->out, h, wo);

    const std::size_t S = session->sensors();
    Eigen::VectorXd accel(3 * static_cast<Eigen::Index>(S));
    Eigen::Array<bool, Eigen::Dynamic, 1> present(static_cast<Eigen::Index>(S));
    const double period_s = static_cast<double>(session->period_us()) * 1e-6;
    const bool live_counters = show_progress();
    const std::uint64_t start = drivers::host_now_us();
    // Samples of the rows written, the cells left empty there, and samples in frames that could
    // not be written any more (standard output closed: `| head`).
    std::uint64_t rows = 0, written = 0, missing = 0, unwritten = 0, next_status = start + 500000;
    bool output_closed = false;
    std::uint64_t status_rows = 0, status_t = start;
    double shown_rate = 0;
    session->run(
        [&](const drivers::Frame& f, std::uint64_t) {
          std::uint64_t here = 0;
          for (std::size_t s = 0; s < S; ++s) {
            const auto i = static_cast<Eigen::Index>(s);
            present(i) = f.present[s];
            for (Eigen::Index ax = 0; ax < 3; ++ax)
              accel(3 * i + ax) =
                  f.present[s] ? f.accel_mps2[s][static_cast<std::size_t>(ax)] : 0.0;
            here += f.present[s] ? 1 : 0;
          }
          if (output_closed) {
            unwritten += here;
            return;
          }
          try {
            writer.write(static_cast<double>(f.index) * period_s, accel, present);
          } catch (const sim::Failure&) {
            // `-o -` into a pipe whose reader went away: the end, not an error.
            if (a->out == "-" && errno == EPIPE) {
              output_closed = stdout_closed() = true;
              unwritten += here;
              return;
            }
            throw;
          }
          ++rows;
          written += here;
          missing += S - here;
        },
        [&] {
          return output_closed || stop_requested() || !session->refusal().empty() ||
                 (a->seconds > 0 &&
                  static_cast<double>(drivers::host_now_us() - start) >= a->seconds * 1e6);
        },
        [&] {
          const std::uint64_t now = drivers::host_now_us();
          if (!live_counters || now < next_status) return;
          shown_rate =
              static_cast<double>(rows - status_rows) * 1e6 / static_cast<double>(now - status_t);
          status_rows = rows;
          status_t = now;
          next_status = now + 500000;
          std::fprintf(stderr,
                       "\r\033[K%s: %.1f rows/s, %llu rows, %llu missing samples, %llu checksum "
                       "errors, %llu reconnects",
                       a->out.c_str(), shown_rate, static_cast<unsigned long long>(rows),
                       static_cast<unsigned long long>(missing),
                       static_cast<unsigned long long>(session->checksum_errors()),
                       static_cast<unsigned long long>(session->reconnects()));
        });
    if (const std::string why = session->refusal(); !why.empty())
      throw sim::Failure(why + (a->out == "-" ? "" : "; no log written"));
    if (!output_closed) {  // else nobody reads the log any more (`| head`)
      writer.close();
      file.commit();
    }
    const double secs = static_cast<double>(drivers::host_now_us() - start) * 1e-6;
    const auto& st = session->assembler_stats();
    const drivers::DecodeDrops drops = session->decode_drops();
    // received = written + late + unused + overflowed + stale + dropped at a closed output,
    // exactly (the
    // assembler drains every sample it was given before run() returns).
    if (quiet()) return;
    std::fprintf(
        stderr,
        "%stakens: wrote %s: %llu rows of %zu sites in %.1f s (%.1f rows/s), %llu samples "
        "received, %llu written, %llu missing samples (empty cells), %llu late, %llu unused, "
        "%llu overflowed, %llu stale (a device's backlog from before the start), %llu "
        "dropped at a closed output, %llu checksum errors, %llu samples "
        "lost by the devices, %llu disconnects, %llu reconnects, %llu reopenings refused "
        "(another device); dropped in decoding: %llu Xbus items of a wrong size, %llu not "
        "finite, %llu Xbus messages cut off, %llu WitMotion packets of an unknown type, %llu HID "
        "reports out of the logical range\n",
        live_counters ? "\r\033[K" : "", a->out.c_str(), static_cast<unsigned long long>(rows), S,
        secs, secs > 0 ? static_cast<double>(rows) / secs : 0.0,
        static_cast<unsigned long long>(session->samples()),
        static_cast<unsigned long long>(written), static_cast<unsigned long long>(missing),
        static_cast<unsigned long long>(st.samples_late),
        static_cast<unsigned long long>(st.samples_unused),
        static_cast<unsigned long long>(st.queue_overflows),
        static_cast<unsigned long long>(st.samples_stale),
        static_cast<unsigned long long>(unwritten),
        static_cast<unsigned long long>(session->checksum_errors()),
        static_cast<unsigned long long>(session->sequence_gaps()),
        static_cast<unsigned long long>(session->disconnects()),
        static_cast<unsigned long long>(session->reconnects()),
        static_cast<unsigned long long>(session->other_devices()),
        static_cast<unsigned long long>(drops.bad_size_items),
        static_cast<unsigned long long>(drops.non_finite_items),
        static_cast<unsigned long long>(drops.cut_off_messages),
        static_cast<unsigned long long>(drops.unknown_packets),
        static_cast<unsigned long long>(drops.out_of_range_values));
    for (const auto& d : session->devices()) {
      if (const auto id = d->identity())
        std::fprintf(stderr,
                     "takens: %s is %s (checked at every reconnection; %llu reopenings refused, "
                     "%llu samples of another device dropped)\n",
                     d->spec().text.c_str(), id->c_str(),
                     static_cast<unsigned long long>(d->counters().other_device.load()),
                     static_cast<unsigned long long>(d->counters().foreign_samples.load()));
      else
        std::fprintf(stderr,
                     "takens: %s: identity not checked (%s, and the port is not a USB adapter): "
                     "a reconnection cannot tell another device at this name\n",
                     d->spec().text.c_str(), no_identity(d->spec().protocol));
    }
  });
}

}  // namespace takens::cli
