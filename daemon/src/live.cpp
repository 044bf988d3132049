#include "contactd/live.hpp"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <memory>

#include "contactd/realtime.hpp"

namespace contactd {
namespace {

void onRawMessage(const lcm_recv_buf_t* rbuf, const char* /*channel*/, void* user) {
  // The receive time, for the source lock: LCM's recv_utime is wall time
  // (it jumps with the clock), so take the monotonic clock here (vDSO).
  static_cast<Pipeline*>(user)->onJointState(rbuf->data, static_cast<int>(rbuf->data_size),
                                             monotonicNanoseconds() / 1000);
}

}  // namespace

void LcmSink::publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t /*utime*/) {
  if (lcm_publish(lcm_, channel.c_str(), data, static_cast<unsigned int>(size)) != 0) ++failures_;
}

lcm_subscription_t* subscribeJointState(lcm_t* lcm, const std::string& channel, Pipeline& pipeline,
                                        int queue_capacity) {
  // The C API directly: the C++ wrapper's raw handler builds a std::string of
  // the channel name for every message.
  // LCM subscribes by regular expression; a configured name is a plain
  // name (letters, digits, _ - / .), so escape its dots to match it alone.
  std::string pattern;
  for (const char c : channel) {
    if (c == '.') pattern += '\\';
    pattern += c;
  }
  lcm_subscription_t* sub = lcm_subscribe(lcm, pattern.c_str(), &onRawMessage, &pipeline);
  if (sub != nullptr) lcm_subscription_set_queue_capacity(sub, queue_capacity);
  return sub;
}

std::int64_t monotonicNanoseconds() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

LiveResult runLive(const DaemonConfig& cfg, const LiveOptions& options, volatile std::sig_atomic_t* stop) {
  const std::string url = options.lcm_url.empty() ? cfg.lcm_url : options.lcm_url;

  // Real-time settings first: threads LCM creates inherit them.
  const RealtimeReport rt = applyRealtime(cfg.realtime);
  if (!rt.ok()) {
    std::string all;
    for (const auto& f : rt.failures) all += "\n  " + f;
    if (cfg.realtime.mode == RealtimeMode::kEnforce)
      throw LiveError("real-time settings refused (realtime.mode enforce):" + all);
    std::fprintf(stderr, "contactd: warning: real-time settings not applied (realtime.mode try):%s\n", all.c_str());
  }
  if (options.verbose && !rt.applied.empty()) {
    std::string all;
    for (const auto& a : rt.applied) all += (all.empty() ? "" : ", ") + a;
    std::fprintf(stderr, "contactd: real time: %s\n", all.c_str());
  }

  std::unique_ptr<lcm_t, void (*)(lcm_t*)> lcm(lcm_create(url.c_str()), &lcm_destroy);
  if (!lcm) throw LiveError("cannot open LCM at '" + url + "'");
  LcmSink sink(lcm.get());
  PipelineOptions popt;
  popt.clock = &monotonicNanoseconds;
  Pipeline pipeline(cfg, sink, popt);
  lcm_subscription_t* sub =
      subscribeJointState(lcm.get(), cfg.channels.joint_state, pipeline, cfg.input.queue_capacity);
  if (sub == nullptr) throw LiveError("cannot subscribe to '" + cfg.channels.joint_state + "' on '" + url + "'");
  if (options.verbose)
    std::fprintf(stderr, "contactd: live on %s, %s -> %s %s %s %s %s\n", url.c_str(), cfg.channels.joint_state.c_str(),
                 cfg.channels.residual.c_str(), cfg.channels.pinv.c_str(), cfg.channels.cpf.c_str(),
                 cfg.channels.particles.c_str(), cfg.channels.status.c_str());

  // The pipeline publishes its status on the sample clock.  While no sample
  // is accepted it cannot: then a "waiting" status goes out once per status
  // period of wall time, so that subscribers see the daemon is alive.  Only
  // then: a sample stream that is merely late by some milliseconds keeps
  // its own schedule.
  const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / cfg.channels.status_rate);
  const int timeout_ms = static_cast<int>(std::clamp<std::int64_t>(period_ns / 1000000, 1, 100));
  std::int64_t seen_statuses = -1;
  std::int64_t seen_accepted = -1;
  std::int64_t last_status_ns = monotonicNanoseconds() - period_ns;
  std::int64_t last_accepted_ns = last_status_ns;
  std::string error;
  while (!*stop) {
    const int r = lcm_handle_timeout(lcm.get(), timeout_ms);
    if (r < 0 && !*stop && errno != EINTR) {
      error = "LCM receive failed on '" + url + "'";
      break;
    }
    const std::int64_t now = monotonicNanoseconds();
    if (pipeline.counters().accepted != seen_accepted) {
      seen_accepted = pipeline.counters().accepted;
      last_accepted_ns = now;
    }
    if (pipeline.statuses() != seen_statuses) {
      seen_statuses = pipeline.statuses();
      last_status_ns = now;
    } else if (now - last_status_ns >= period_ns && now - last_accepted_ns >= period_ns) {
      pipeline.publishStatus("waiting");
      seen_statuses = pipeline.statuses();
      last_status_ns = now;
    }
  }
  pipeline.publishStatus("stopping");
  lcm_unsubscribe(lcm.get(), sub);
  LiveResult res;
  res.counters = pipeline.counters();
  res.publish_failures = sink.failures();
  if (!error.empty()) throw LiveError(error);
  return res;
}

}  // namespace contactd
