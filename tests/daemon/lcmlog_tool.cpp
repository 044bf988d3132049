// lcmlog_tool: checks on contactd's logs for the CTest scripts.
//
//   lcmlog_tool compare EXPECTED ACTUAL [--tol T]
//       The output channels' events of both logs (residual, pinv, cpf,
//       particles, status), in order, with equal channels and timestamps,
//       decoded and compared field by field: integers and strings exactly,
//       doubles to |a - b| <= T max(1, |a|, |b|) (default 1e-9).  Exit 0 if
//       equal, 1 with the first differences listed otherwise.
//   lcmlog_tool make-bad IN OUT
//       OUT = IN's events with bad JOINT_STATE messages (one of each kind)
//       inserted after the 100th joint state, for the live tests.
//   lcmlog_tool record URL OUT SECONDS
//       Record every channel on URL into OUT until SIGINT/SIGTERM or SECONDS
//       pass.  Unlike Debian's lcm-logger 1.3.1 (whose subscription keeps the
//       default queue of 30 messages and drops bursts when it is descheduled
//       on a loaded machine), its subscription queues 1,000,000 messages.
//   lcmlog_tool check-live CONFIG SENT RECEIVED
//       RECEIVED (recorded from a live contactd fed SENT) against what the
//       pipeline makes of SENT: the last status is "stopping" and its
//       counters equal those of SENT run through a Pipeline, and there is one
//       residual, pinv and cpf message per accepted sample.
//   lcmlog_tool events LOG [CHANNEL]
//       List LOG's events and damages with their byte offsets (see
//       listEvents), or with CHANNEL print how many events it has.
//
// Every log is read with contactd::LogReader (damage is skipped and reported
// on stderr) and written with contactd::LogWriter.
// Exit 2 on bad usage or unreadable files.

#include <signal.h>
#include <time.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <cerrno>
#include <memory>

#include <lcm/lcm.h>

#include "contact_estimation/contact_estimate_t.hpp"
#include "contact_estimation/contact_particles_t.hpp"
#include "contact_estimation/contactd_status_v2_t.hpp"
#include "contact_estimation/joint_state_t.hpp"
#include "contact_estimation/residual_t.hpp"
#include "contactd/config.hpp"
#include "contactd/log_io.hpp"
#include "contactd/pipeline.hpp"

namespace {

namespace ce = contact_estimation;

struct Event {
  std::int64_t timestamp;
  std::string channel;
  std::vector<std::uint8_t> data;
};

/// decode() that treats the generated code's exceptions (negative lengths)
/// as a failure; true if the whole buffer decoded.
template <typename T>
bool safeDecode(T* m, const std::vector<std::uint8_t>& data) {
  try {
    return m->decode(data.data(), 0, static_cast<int>(data.size())) == static_cast<int>(data.size());
  } catch (const std::exception&) {
    return false;
  }
}

/// Every valid event of a log, through contactd's checked reader; damage is
/// reported on stderr (and skipped).
bool readLog(const std::string& path, std::vector<Event>* events) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    std::fprintf(stderr, "lcmlog_tool: %s: cannot open: %s\n", path.c_str(), std::strerror(errno));
    return false;
  }
  bool ok = true;
  try {
    contactd::LogReader reader(f, path);
    contactd::LogEvent ev;
    while (reader.next(&ev))
      events->push_back(
          {ev.timestamp, std::string(ev.channel), std::vector<std::uint8_t>(ev.data, ev.data + ev.datalen)});
    for (const auto& d : reader.damages())
      std::fprintf(stderr, "lcmlog_tool: %s: damaged at byte %lld: %lld bytes skipped (%s)\n", path.c_str(),
                   static_cast<long long>(d.offset), static_cast<long long>(d.skipped), d.what.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lcmlog_tool: %s\n", e.what());
    ok = false;
  }
  std::fclose(f);
  return ok;
}

/// lcmlog_tool events LOG [CHANNEL]: one line per event ("event OFFSET SIZE
/// EVENTNUM TIMESTAMP CHANNEL DATALEN") and per damage ("damage OFFSET
/// SKIPPED SYNC_WORDS WHAT"), then "total EVENTS DAMAGES DAMAGED_BYTES
/// LAST_CHANNEL END_OFFSET"; with CHANNEL only the count of its events.
int listEvents(const std::string& path, const std::string& only) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    std::fprintf(stderr, "lcmlog_tool: %s: cannot open: %s\n", path.c_str(), std::strerror(errno));
    return 2;
  }
  contactd::LogReader reader(f, path);
  contactd::LogEvent ev;
  long long n = 0, matching = 0;
  std::size_t damages = 0;
  std::string last;
  long long end = 0;
  while (reader.next(&ev)) {
    for (; damages < reader.damages().size(); ++damages) {
      const auto& d = reader.damages()[damages];
      if (only.empty())
        std::printf("damage %lld %lld %lld %s\n", static_cast<long long>(d.offset), static_cast<long long>(d.skipped),
                    static_cast<long long>(d.sync_words), d.what.c_str());
    }
    ++n;
    last = std::string(ev.channel);
    end = ev.offset + ev.size;
    if (ev.channel == only) ++matching;
    if (only.empty())
      std::printf("event %lld %lld %lld %lld %s %d\n", static_cast<long long>(ev.offset),
                  static_cast<long long>(ev.size), static_cast<long long>(ev.eventnum),
                  static_cast<long long>(ev.timestamp), last.c_str(), ev.datalen);
  }
  for (; damages < reader.damages().size(); ++damages) {
    const auto& d = reader.damages()[damages];
    if (only.empty())
      std::printf("damage %lld %lld %lld %s\n", static_cast<long long>(d.offset), static_cast<long long>(d.skipped),
                  static_cast<long long>(d.sync_words), d.what.c_str());
  }
  std::fclose(f);
  if (!only.empty()) {
    std::printf("%lld\n", matching);
    return 0;
  }
  std::printf("total %lld %zu %lld %s %lld\n", n, reader.damages().size(),
              static_cast<long long>(reader.damagedBytes()), last.empty() ? "-" : last.c_str(), end);
  return 0;
}

/// Collects differences between two decoded messages.
class Diff {
 public:
  explicit Diff(double tol) : tol_(tol) {}
  void num(const std::string& what, double a, double b) {
    const double scale = std::max({1.0, std::abs(a), std::abs(b)});
    const bool same = (std::isnan(a) && std::isnan(b)) || std::abs(a - b) <= tol_ * scale;
    if (!same) add(what, a, b);
  }
  void exact(const std::string& what, long long a, long long b) {
    if (a != b) add(what, static_cast<double>(a), static_cast<double>(b));
  }
  void text(const std::string& what, const std::string& a, const std::string& b) {
    if (a != b) diffs.push_back(what + ": '" + a + "' vs '" + b + "'");
  }
  std::vector<std::string> diffs;

 private:
  void add(const std::string& what, double a, double b) {
    std::ostringstream os;
    os.precision(17);
    os << what << ": " << a << " vs " << b;
    diffs.push_back(os.str());
  }
  double tol_;
};

void comparePoint(Diff& d, const std::string& at, const ce::contact_point_t& a, const ce::contact_point_t& b) {
  d.exact(at + ".link_index", a.link_index, b.link_index);
  d.text(at + ".link_name", a.link_name, b.link_name);
  for (int k = 0; k < 3; ++k) {
    d.num(at + ".point_link[" + std::to_string(k) + "]", a.point_link[k], b.point_link[k]);
    d.num(at + ".point_base[" + std::to_string(k) + "]", a.point_base[k], b.point_base[k]);
    d.num(at + ".force_base[" + std::to_string(k) + "]", a.force_base[k], b.force_base[k]);
  }
  d.num(at + ".probability", a.probability, b.probability);
  d.num(at + ".spread", a.spread, b.spread);
}

template <typename T>
bool decodeBoth(const Event& ea, const Event& eb, T* a, T* b, Diff& d) {
  if (!safeDecode(a, ea.data) || !safeDecode(b, eb.data)) {
    d.diffs.push_back("undecodable " + ea.channel + " event");
    return false;
  }
  return true;
}

void compareEvent(const contactd::Channels& ch, const Event& ea, const Event& eb, Diff& d) {
  if (ea.channel == ch.residual) {
    ce::residual_t a, b;
    if (!decodeBoth(ea, eb, &a, &b, d)) return;
    d.exact("utime", a.utime, b.utime);
    d.exact("num_joints", a.num_joints, b.num_joints);
    d.exact("in_contact", a.in_contact, b.in_contact);
    d.exact("link_index", a.link_index, b.link_index);
    for (int j = 0; j < std::min(a.num_joints, b.num_joints); ++j) {
      d.num("residual[" + std::to_string(j) + "]", a.residual[static_cast<std::size_t>(j)],
            b.residual[static_cast<std::size_t>(j)]);
      d.num("threshold[" + std::to_string(j) + "]", a.threshold[static_cast<std::size_t>(j)],
            b.threshold[static_cast<std::size_t>(j)]);
    }
  } else if (ea.channel == ch.pinv || ea.channel == ch.cpf) {
    ce::contact_estimate_t a, b;
    if (!decodeBoth(ea, eb, &a, &b, d)) return;
    d.exact("utime", a.utime, b.utime);
    d.exact("method", a.method, b.method);
    d.num("fit_error", a.fit_error, b.fit_error);
    d.num("condition_number", a.condition_number, b.condition_number);
    d.exact("num_contacts", a.num_contacts, b.num_contacts);
    d.exact("num_alternatives", a.num_alternatives, b.num_alternatives);
    for (int k = 0; k < std::min(a.num_contacts, b.num_contacts); ++k)
      comparePoint(d, "contacts[" + std::to_string(k) + "]", a.contacts[static_cast<std::size_t>(k)],
                   b.contacts[static_cast<std::size_t>(k)]);
    for (int k = 0; k < std::min(a.num_alternatives, b.num_alternatives); ++k)
      comparePoint(d, "alternatives[" + std::to_string(k) + "]", a.alternatives[static_cast<std::size_t>(k)],
                   b.alternatives[static_cast<std::size_t>(k)]);
  } else if (ea.channel == ch.particles) {
    ce::contact_particles_t a, b;
    if (!decodeBoth(ea, eb, &a, &b, d)) return;
    d.exact("utime", a.utime, b.utime);
    d.exact("link_index", a.link_index, b.link_index);
    d.exact("num_particles", a.num_particles, b.num_particles);
    for (int i = 0; i < std::min(a.num_particles, b.num_particles); ++i) {
      const auto u = static_cast<std::size_t>(i);
      for (int k = 0; k < 3; ++k)
        d.num("point_link[" + std::to_string(i) + "][" + std::to_string(k) + "]",
              a.point_link[u][static_cast<std::size_t>(k)], b.point_link[u][static_cast<std::size_t>(k)]);
      d.num("weight[" + std::to_string(i) + "]", a.weight[u], b.weight[u]);
    }
  } else if (ea.channel == ch.status) {
    ce::contactd_status_v2_t a, b;
    if (!decodeBoth(ea, eb, &a, &b, d)) return;
    d.exact("utime", a.utime, b.utime);
    d.exact("received", a.received, b.received);
    d.exact("accepted", a.accepted, b.accepted);
    d.exact("num_reasons", a.num_reasons, b.num_reasons);
    for (int i = 0; i < std::min(a.num_reasons, b.num_reasons); ++i) {
      const auto u = static_cast<std::size_t>(i);
      d.text("reject_reason[" + std::to_string(i) + "]", a.reject_reason[u], b.reject_reason[u]);
      d.exact("rejected[" + a.reject_reason[u] + "]", a.rejected[u], b.rejected[u]);
    }
    d.exact("resets", a.resets, b.resets);
    d.exact("in_contact", a.in_contact, b.in_contact);
    d.exact("link_index", a.link_index, b.link_index);
    d.exact("filter_active", a.filter_active, b.filter_active);
    d.exact("num_particles", a.num_particles, b.num_particles);
    d.num("cycle_us_p50", a.cycle_us_p50, b.cycle_us_p50);
    d.num("cycle_us_p99", a.cycle_us_p99, b.cycle_us_p99);
    d.num("cycle_us_max", a.cycle_us_max, b.cycle_us_max);
    d.text("state", a.state, b.state);
  }
}

bool isOutput(const contactd::Channels& ch, const std::string& c) {
  return c == ch.residual || c == ch.pinv || c == ch.cpf || c == ch.particles || c == ch.status;
}

int compare(const std::string& expected, const std::string& actual, double tol) {
  std::vector<Event> a_all, b_all;
  if (!readLog(expected, &a_all) || !readLog(actual, &b_all)) return 2;
  const contactd::Channels ch;  // default channel names
  std::vector<const Event*> a, b;
  for (const auto& e : a_all)
    if (isOutput(ch, e.channel)) a.push_back(&e);
  for (const auto& e : b_all)
    if (isOutput(ch, e.channel)) b.push_back(&e);
  int reported = 0;
  long differing = 0;
  if (a.size() != b.size()) {
    std::printf("different number of output events: %zu expected, %zu actual\n", a.size(), b.size());
    ++differing;
  }
  const std::size_t n = std::min(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    Diff d(tol);
    if (a[i]->channel != b[i]->channel) {
      d.text("channel", a[i]->channel, b[i]->channel);
    } else {
      d.exact("timestamp", a[i]->timestamp, b[i]->timestamp);
      compareEvent(ch, *a[i], *b[i], d);
    }
    if (d.diffs.empty()) continue;
    ++differing;
    if (reported < 20) {
      for (const auto& s : d.diffs)
        if (reported++ < 20) std::printf("event %zu (%s): %s\n", i, a[i]->channel.c_str(), s.c_str());
    }
  }
  if (differing) {
    std::printf("%ld of %zu output events differ (tolerance %g)\n", differing, std::max(a.size(), b.size()), tol);
    return 1;
  }
  std::printf("%zu output events equal (tolerance %g)\n", n, tol);
  return 0;
}

void putBigEndian(std::vector<std::uint8_t>& b, std::size_t at, std::uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i, v >>= 8) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v);
}

int makeBad(const std::string& in, const std::string& out) {
  std::vector<Event> events;
  if (!readLog(in, &events)) return 2;
  std::unique_ptr<contactd::LogWriter> log;
  try {
    log = std::make_unique<contactd::LogWriter>(out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lcmlog_tool: %s\n", e.what());
    return 2;
  }
  const auto write = [&](const Event& e) {
    try {
      log->write(e.timestamp, e.channel, e.data.data(), static_cast<std::int64_t>(e.data.size()));
      return true;
    } catch (const std::exception& ex) {
      std::fprintf(stderr, "lcmlog_tool: %s\n", ex.what());
      return false;
    }
  };
  int joint_states = 0;
  std::vector<std::uint8_t> prev;
  int bad = 0;
  for (const auto& e : events) {
    if (!write(e)) return 2;
    if (e.channel != contactd::contract::kJointStateChannel) continue;
    if (++joint_states != 100) {
      prev = e.data;
      continue;
    }
    const std::vector<std::uint8_t>& g = e.data;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::uint64_t nan_bits;
    std::memcpy(&nan_bits, &nan, 8);
    std::vector<std::vector<std::uint8_t>> msgs;
    msgs.emplace_back(g.begin(), g.begin() + 30);                           // truncated
    msgs.push_back(g), msgs.back()[1] ^= 0x40;                              // wrong fingerprint
    msgs.push_back(g), putBigEndian(msgs.back(), 16, 0xfffffff0u, 4);       // negative num_joints
    msgs.push_back(g), putBigEndian(msgs.back(), 16, 0x40000000u, 4);       // huge num_joints
    msgs.push_back(g), putBigEndian(msgs.back(), 20 + 8 * 3, nan_bits, 8);  // NaN position
    msgs.push_back(prev);                                                   // repeated (older) sample
    msgs.emplace_back(std::vector<std::uint8_t>{1, 2, 3});                  // garbage
    for (const auto& m : msgs) {
      Event b{e.timestamp, e.channel, m};
      if (!write(b)) return 2;
      ++bad;
    }
  }
  try {
    log->close();
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "lcmlog_tool: %s\n", ex.what());
    return 2;
  }
  std::printf("%s: %d joint states, %d bad messages inserted\n", out.c_str(), joint_states, bad);
  return joint_states >= 100 ? 0 : 1;
}

volatile std::sig_atomic_t g_stop = 0;
extern "C" void onSignal(int) { g_stop = 1; }

struct Recorder {
  contactd::LogWriter* log;
  long events = 0;
  bool failed = false;
};

void onAnyMessage(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  auto* r = static_cast<Recorder*>(user);
  if (r->failed) return;
  try {
    r->log->write(rbuf->recv_utime, channel, rbuf->data, static_cast<std::int64_t>(rbuf->data_size));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lcmlog_tool: %s\n", e.what());
    r->failed = true;
  }
  ++r->events;
}

int record(const std::string& url, const std::string& out, double seconds) {
  struct sigaction sa {};
  sa.sa_handler = &onSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::unique_ptr<contactd::LogWriter> log;
  try {
    log = std::make_unique<contactd::LogWriter>(out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lcmlog_tool: %s\n", e.what());
    return 2;
  }
  lcm_t* lcm = lcm_create(url.c_str());
  if (!lcm) {
    std::fprintf(stderr, "lcmlog_tool: cannot open %s\n", url.c_str());
    return 2;
  }
  Recorder r{log.get()};
  lcm_subscription_t* sub = lcm_subscribe(lcm, ".*", &onAnyMessage, &r);
  lcm_subscription_set_queue_capacity(sub, 1000000);
  std::printf("recording %s\n", url.c_str());
  std::fflush(stdout);
  timespec t0{}, t{};
  clock_gettime(CLOCK_MONOTONIC, &t0);
  while (!g_stop) {
    lcm_handle_timeout(lcm, 50);
    clock_gettime(CLOCK_MONOTONIC, &t);
    if (static_cast<double>(t.tv_sec - t0.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec - t0.tv_nsec) > seconds) break;
  }
  while (lcm_handle_timeout(lcm, 0) > 0) {
  }
  lcm_unsubscribe(lcm, sub);
  lcm_destroy(lcm);
  try {
    log->close();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lcmlog_tool: %s\n", e.what());
    r.failed = true;
  }
  std::printf("recorded %ld events into %s\n", r.events, out.c_str());
  return r.failed ? 1 : 0;
}

class NullSink : public contactd::Sink {
 public:
  void publish(const std::string&, const std::uint8_t*, int, std::int64_t) override {}
};

int checkLive(const std::string& config, const std::string& sent, const std::string& received) {
  contactd::DaemonConfig cfg;
  try {
    cfg = contactd::loadConfig(config);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lcmlog_tool: %s\n", e.what());
    return 2;
  }
  std::vector<Event> in, out;
  if (!readLog(sent, &in) || !readLog(received, &out)) return 2;
  NullSink null;
  contactd::Pipeline expected(cfg, null);
  for (const auto& e : in)
    if (e.channel == cfg.channels.joint_state) expected.onJointState(e.data.data(), static_cast<int>(e.data.size()));
  std::map<std::string, long> count;
  ce::contactd_status_v2_t last;
  bool have_status = false;
  double max_cycle = 0.0;
  for (const auto& e : out) {
    ++count[e.channel];
    if (e.channel == cfg.channels.status && safeDecode(&last, e.data)) {
      have_status = true;
      max_cycle = std::max(max_cycle, last.cycle_us_max);
    }
  }
  // The estimates answer sent samples, each once.
  std::map<std::int64_t, int> sent_utimes, cpf_utimes;
  for (const auto& e : in) {
    // Only well-formed ones: the generated decode first allocates whatever
    // num_joints asks for.
    ce::joint_state_t js;
    const auto& d = e.data;
    const std::int32_t n = d.size() >= 20
                               ? static_cast<std::int32_t>(std::uint32_t{d[16]} << 24 | std::uint32_t{d[17]} << 16 |
                                                           std::uint32_t{d[18]} << 8 | std::uint32_t{d[19]})
                               : -1;
    const bool well_formed = n >= 0 && n <= 64 && d.size() == 20 + 24 * static_cast<std::size_t>(n);
    if (e.channel == cfg.channels.joint_state && well_formed && safeDecode(&js, e.data)) ++sent_utimes[js.utime];
  }
  long unmatched = 0, duplicated = 0;
  for (const auto& e : out) {
    ce::contact_estimate_t m;
    if (e.channel != cfg.channels.cpf || !safeDecode(&m, e.data)) continue;
    if (!sent_utimes.count(m.utime)) ++unmatched;
    if (++cpf_utimes[m.utime] > 1) ++duplicated;
  }
  for (const auto& kv : count) std::printf("received %-18s %ld\n", kv.first.c_str(), kv.second);
  int failures = 0;
  const auto check = [&](bool ok, const std::string& what) {
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
    failures += ok ? 0 : 1;
  };
  const auto& c = expected.counters();
  check(have_status, "a status message was received");
  if (!have_status) return 1;
  check(last.state == "stopping", "the last status says 'stopping' (got '" + last.state + "')");
  check(last.received == c.received,
        "status.received " + std::to_string(last.received) + " == sent " + std::to_string(c.received));
  check(last.accepted == c.accepted,
        "status.accepted " + std::to_string(last.accepted) + " == expected " + std::to_string(c.accepted));
  for (int i = 0; i < contactd::kNumRejectReasons && i < last.num_reasons; ++i) {
    const auto u = static_cast<std::size_t>(i);
    check(last.rejected[u] == c.rejected[u], "status.rejected[" + last.reject_reason[u] + "] " +
                                                 std::to_string(last.rejected[u]) + " == expected " +
                                                 std::to_string(c.rejected[u]));
  }
  check(
      last.received == last.accepted +
                           [&] {
                             long long s = 0;
                             for (auto r : last.rejected) s += r;
                             return s;
                           }(),
      "received == accepted + sum(rejected)");
  // The counters above are contactd's own and exact.  The recorder can
  // still lose messages on a loaded machine (its JOINT_STATE count shows
  // how many); the outputs must arrive as reliably as that, within 5 % of
  // the accepted samples.
  const long recorded_js = count[cfg.channels.joint_state];
  const double recorder_share =
      c.received > 0 ? static_cast<double>(recorded_js) / static_cast<double>(c.received) : 1.0;
  std::printf("the recorder got %ld of %lld sent joint-state messages (%.1f %%)\n", recorded_js,
              static_cast<long long>(c.received), 100.0 * recorder_share);
  for (const std::string* chan : {&cfg.channels.residual, &cfg.channels.pinv, &cfg.channels.cpf}) {
    const long got = count[*chan];
    const double need = (std::min(1.0, recorder_share) - 0.05) * static_cast<double>(c.accepted);
    check(got <= c.accepted && static_cast<double>(got) >= need,
          *chan + ": " + std::to_string(got) + " recorded for " + std::to_string(c.accepted) +
              " accepted samples (recorder's own loss + 5 % allowed)");
  }
  check(unmatched == 0,
        "every " + cfg.channels.cpf + " answers a sent sample (" + std::to_string(unmatched) + " do not)");
  check(duplicated == 0, "no sample answered twice (" + std::to_string(duplicated) + ")");
  check(max_cycle > 0.0 || c.accepted == 0,
        "live statuses carry cycle times (max " + std::to_string(max_cycle) + " us)");
  return failures ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> a(argv + 1, argv + argc);
  if (a.size() >= 3 && a[0] == "compare") {
    double tol = 1e-9;
    if (a.size() == 5 && a[3] == "--tol")
      tol = std::atof(a[4].c_str());
    else if (a.size() != 3)
      return 2;
    return compare(a[1], a[2], tol);
  }
  if (a.size() == 3 && a[0] == "make-bad") return makeBad(a[1], a[2]);
  if (a.size() == 4 && a[0] == "record") return record(a[1], a[2], std::atof(a[3].c_str()));
  if (a.size() == 4 && a[0] == "check-live") return checkLive(a[1], a[2], a[3]);
  if ((a.size() == 2 || a.size() == 3) && a[0] == "events") return listEvents(a[1], a.size() == 3 ? a[2] : "");
  std::fprintf(stderr,
               "usage: lcmlog_tool compare EXPECTED ACTUAL [--tol T]\n"
               "       lcmlog_tool make-bad IN OUT\n"
               "       lcmlog_tool record URL OUT SECONDS\n"
               "       lcmlog_tool check-live CONFIG SENT RECEIVED\n"
               "       lcmlog_tool events LOG [CHANNEL]\n");
  return 2;
}
