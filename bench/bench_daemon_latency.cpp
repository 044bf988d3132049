// End-to-end latency of a live contactd: publish JOINT_STATE at a fixed rate
// and time each until its CONTACT_CPF answer (matched by utime) arrives.
// Run by bench/bench_latency.sh inside a private network namespace.
//
//   bench_daemon_latency [--url URL] [--seconds S] [--rate HZ] [--config FILE]
//                        [--answer-channel NAME] [--dump FILE]
//
// --answer-channel: the channel answers are timed on (default the config's
// CONTACT_CPF); --dump: also write one line per sample to FILE, "k latency_us"
// (latency -1 for a lost sample), for bench/latency_summary.py;
// --detection-dump: the same for the detection (the config's
// CONTACT_RESIDUAL, which contactd publishes before pseudoinversion and the
// filter run).  With it, the first sample answered with a contact estimate
// (the filter's start) is printed with both its latencies.
//
// Publisher and subscriber are two LCM instances in one process, on one
// clock (CLOCK_MONOTONIC).  The samples come from the synthetic link-6
// scenario (contact from 2 s on), so the particle filter runs for most of the
// run.  Prints p50/p90/p99/p99.9/max latency, us, and lost messages.

#include <time.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include <lcm/lcm.h>

#include "bench_args.hpp"
#include "contact_estimation/contact_estimate_t.hpp"
#include "contact_estimation/residual_t.hpp"
#include "contactd/config.hpp"
#include "contactd_testing/synthetic_scenario.hpp"

namespace {

std::int64_t nowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

template <class Message>
struct Receiver {
  std::int64_t first_utime = 0;
  std::vector<std::int64_t> recv_ns;  // by sample index
  std::int64_t first_contact = -1;    // the first sample answered with a contact (estimates only)
  std::atomic<long> received{0};
  std::atomic<long> unmatched{0};
  Message msg;
};

bool hasContact(const contact_estimation::contact_estimate_t& m) { return m.num_contacts > 0; }
bool hasContact(const contact_estimation::residual_t&) { return false; }

template <class Message>
void onAnswer(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  const std::int64_t t = nowNs();
  auto* r = static_cast<Receiver<Message>*>(user);
  if (r->msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
  const std::int64_t k = (r->msg.utime - r->first_utime) / 1000;
  if (k < 0 || k >= static_cast<std::int64_t>(r->recv_ns.size()) || r->recv_ns[static_cast<std::size_t>(k)] != 0) {
    ++r->unmatched;
    return;
  }
  r->recv_ns[static_cast<std::size_t>(k)] = t;
  if (r->first_contact < 0 && hasContact(r->msg)) r->first_contact = k;
  ++r->received;
}

/// "k latency_us" per sample (-1: lost).
bool writeDump(const std::string& path, const std::vector<std::int64_t>& recv_ns,
               const std::vector<std::int64_t>& sent_ns) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return false;
  for (std::size_t i = 0; i < recv_ns.size(); ++i) {
    const double us = recv_ns[i] == 0 ? -1.0 : 1e-3 * static_cast<double>(recv_ns[i] - sent_ns[i]);
    std::fprintf(f, "%zu %.3f\n", i, us);
  }
  return std::fclose(f) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::string config = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus.yaml";
  std::string answer_channel, dump, detection_dump;
  double seconds = 60.0, rate = 1000.0;
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "bench_daemon_latency: %s needs a value\n", a.c_str());
      return 2;
    }
    if (a == "--url") {
      url = argv[i + 1];
    } else if (a == "--seconds") {
      if (!bench_args::number("bench_daemon_latency", "--seconds", argv[i + 1], 0.1, 3600.0, &seconds)) return 2;
    } else if (a == "--rate") {
      if (!bench_args::number("bench_daemon_latency", "--rate", argv[i + 1], 1.0, 100000.0, &rate)) return 2;
    } else if (a == "--config") {
      config = argv[i + 1];
    } else if (a == "--answer-channel") {
      answer_channel = argv[i + 1];
    } else if (a == "--dump") {
      dump = argv[i + 1];
    } else if (a == "--detection-dump") {
      detection_dump = argv[i + 1];
    } else {
      std::fprintf(stderr, "bench_daemon_latency: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  const contactd::DaemonConfig cfg = contactd::loadConfig(config);
  if (answer_channel.empty()) answer_channel = cfg.channels.cpf;
  contactd_testing::SyntheticConfig sc;
  sc.duration = seconds;
  sc.sample_period = 1e-3;  // utimes 1 ms apart whatever the send rate (matching by utime)
  sc.onset = std::min(2.0, 0.1 * seconds);
  sc.tilt_axis_L = contact::Vec3::UnitY();
  const contactd_testing::SyntheticScenario s(*cfg.model, *cfg.surfaces, sc);

  lcm_t* pub = lcm_create(url.c_str());
  lcm_t* sub = lcm_create(url.c_str());
  if (!pub || !sub) {
    std::fprintf(stderr, "bench_daemon_latency: cannot open %s\n", url.c_str());
    return 1;
  }
  Receiver<contact_estimation::contact_estimate_t> rx;
  rx.first_utime = s.sample(0).utime;
  rx.recv_ns.assign(static_cast<std::size_t>(s.size()), 0);
  lcm_subscription_t* cs =
      lcm_subscribe(sub, answer_channel.c_str(), &onAnswer<contact_estimation::contact_estimate_t>, &rx);
  lcm_subscription_set_queue_capacity(cs, 10000);
  Receiver<contact_estimation::residual_t> det;
  det.first_utime = rx.first_utime;
  det.recv_ns.assign(static_cast<std::size_t>(s.size()), 0);
  if (!detection_dump.empty()) {
    lcm_subscription_t* ds =
        lcm_subscribe(sub, cfg.channels.residual.c_str(), &onAnswer<contact_estimation::residual_t>, &det);
    lcm_subscription_set_queue_capacity(ds, 10000);
  }
  std::atomic<bool> stop{false};
  std::thread listener([&] {
    while (!stop) lcm_handle_timeout(sub, 50);
  });

  std::vector<std::int64_t> sent_ns(static_cast<std::size_t>(s.size()), 0);
  const std::int64_t period = static_cast<std::int64_t>(1e9 / rate);
  std::int64_t next = nowNs() + 200000000;  // 0.2 s to settle
  std::fprintf(stderr, "bench_daemon_latency: %d samples at %.0f Hz on %s ...\n", s.size(), rate, url.c_str());
  for (int k = 0; k < s.size(); ++k) {
    timespec ts{static_cast<time_t>(next / 1000000000), static_cast<long>(next % 1000000000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    const auto& m = s.encoded(k);
    sent_ns[static_cast<std::size_t>(k)] = nowNs();
    lcm_publish(pub, cfg.channels.joint_state.c_str(), m.data(), static_cast<unsigned>(m.size()));
    next += period;
  }
  const std::int64_t end = nowNs() + 500000000;
  while (nowNs() < end && rx.received < s.size()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  stop = true;
  listener.join();

  std::vector<double> lat, lat_active;
  for (int k = 0; k < s.size(); ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (rx.recv_ns[i] == 0) continue;
    const double us = 1e-3 * static_cast<double>(rx.recv_ns[i] - sent_ns[i]);
    lat.push_back(us);
    if (s.truth(k).active && k > (sc.onset + 0.5) * 1000) lat_active.push_back(us);
  }
  const auto report = [](const char* what, std::vector<double> v) {
    if (v.empty()) return;
    std::sort(v.begin(), v.end());
    const auto at = [&](double p) {
      const auto r = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
      return v[std::min(v.size() - 1, r == 0 ? 0 : r - 1)];
    };
    std::printf("  %-24s n=%6zu  p50 %7.1f  p90 %7.1f  p99 %7.1f  p99.9 %8.1f  max %8.1f us\n", what, v.size(), at(0.5),
                at(0.9), at(0.99), at(0.999), v.back());
  };
  for (const auto& [path, recv] : {std::make_pair(dump, &rx.recv_ns), std::make_pair(detection_dump, &det.recv_ns)}) {
    if (!path.empty() && !writeDump(path, *recv, sent_ns)) {
      std::fprintf(stderr, "bench_daemon_latency: cannot write %s\n", path.c_str());
      return 1;
    }
  }
  std::printf("publish JOINT_STATE -> receive %s, %s, %.0f Hz, %.0f s:\n", answer_channel.c_str(), url.c_str(), rate,
              seconds);
  report("all samples", lat);
  report("filter running", lat_active);
  std::printf("  sent %d, answered %ld, lost %ld (%.3f %%), unmatched %ld\n", s.size(), rx.received.load(),
              s.size() - rx.received.load(), 100.0 * static_cast<double>(s.size() - rx.received.load()) / s.size(),
              rx.unmatched.load());
  if (!detection_dump.empty() && det.received > 0) {
    std::vector<double> d;
    for (int k = 0; k < s.size(); ++k) {
      const auto i = static_cast<std::size_t>(k);
      if (det.recv_ns[i] != 0) d.push_back(1e-3 * static_cast<double>(det.recv_ns[i] - sent_ns[i]));
    }
    std::printf("publish JOINT_STATE -> receive %s (the detection):\n", cfg.channels.residual.c_str());
    report("all samples", d);
    std::printf("  answered %ld, lost %ld\n", det.received.load(), s.size() - det.received.load());
    const std::int64_t k = rx.first_contact;
    if (k >= 0 && rx.recv_ns[static_cast<std::size_t>(k)] != 0 && det.recv_ns[static_cast<std::size_t>(k)] != 0) {
      const auto i = static_cast<std::size_t>(k);
      std::printf("  first estimate with a contact (sample %lld): detection %.1f us, estimate %.1f us\n",
                  static_cast<long long>(k), 1e-3 * static_cast<double>(det.recv_ns[i] - sent_ns[i]),
                  1e-3 * static_cast<double>(rx.recv_ns[i] - sent_ns[i]));
    }
  }
  lcm_destroy(pub);
  lcm_destroy(sub);
  return 0;
}
