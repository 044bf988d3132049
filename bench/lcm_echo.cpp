// The baseline of bench/bench_latency.sh: a bare LCM echo.  It subscribes to
// JOINT_STATE and, for every message, decodes it and publishes at once on
// CONTACT_CPF a contact_estimate_t of the size contactd's particle-filter
// answer has (one contact and kMaxModes - 1 alternatives) with the sample's
// utime.  Same LCM library, same sockets, same decode/encode work per message
// as contactd, no estimation: what is left of contactd's latency above this
// echo's is contactd's own.
//
//   lcm_echo [--url URL] [--joint-channel NAME] [--answer-channel NAME]
//
// Runs until SIGINT/SIGTERM; prints the number of messages echoed, and of
// those that did not decode, to stderr on exit.

#include <lcm/lcm.h>

#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "contact/mode_tracker.hpp"
#include "contact_estimation/contact_estimate_t.hpp"
#include "contact_estimation/joint_state_t.hpp"
#include "contact_estimation/joint_state_v2_t.hpp"
#include "contactd/contract.hpp"

namespace {

std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop = true; }

namespace ce = contact_estimation;

struct Echo {
  lcm_t* lcm = nullptr;
  std::string answer_channel;
  ce::joint_state_t in;
  ce::joint_state_v2_t in2;
  ce::contact_estimate_t out;
  std::vector<std::uint8_t> buf;
  long echoed = 0, undecodable = 0;
};

void onJointState(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* e = static_cast<Echo*>(user);
  const int size = static_cast<int>(rbuf->data_size);
  std::int64_t utime = 0;
  if (e->in.decode(rbuf->data, 0, size) >= 0) {
    utime = e->in.utime;
  } else if (e->in2.decode(rbuf->data, 0, size) >= 0) {
    utime = e->in2.utime;
  } else {
    ++e->undecodable;
    return;
  }
  e->out.utime = utime;
  const int len = e->out.encode(e->buf.data(), 0, static_cast<int>(e->buf.size()));
  if (len < 0) return;
  lcm_publish(e->lcm, e->answer_channel.c_str(), e->buf.data(), static_cast<unsigned>(len));
  ++e->echoed;
}

}  // namespace

int main(int argc, char** argv) {
  std::string url = contactd::contract::kDefaultLcmUrl;
  std::string joint_channel = contactd::contract::kJointStateChannel;
  Echo e;
  e.answer_channel = contactd::contract::kCpfChannel;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "lcm_echo: %s needs a value\n", a.c_str());
      return 2;
    }
    const char* v = argv[++i];
    if (a == "--url") {
      url = v;
    } else if (a == "--joint-channel") {
      joint_channel = v;
    } else if (a == "--answer-channel") {
      e.answer_channel = v;
    } else {
      std::fprintf(stderr, "lcm_echo: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  // The answer contactd's particle filter publishes: one contact and the
  // alternatives, encoded into a buffer sized once.
  ce::contact_point_t blank{};
  e.out.method = ce::contact_estimate_t::METHOD_PARTICLE_FILTER;
  e.out.num_contacts = 1;
  e.out.contacts.assign(1, blank);
  e.out.num_alternatives = contact::kMaxModes - 1;
  e.out.alternatives.assign(static_cast<std::size_t>(contact::kMaxModes - 1), blank);
  e.buf.resize(static_cast<std::size_t>(e.out.getEncodedSize()));

  e.lcm = lcm_create(url.c_str());
  if (!e.lcm) {
    std::fprintf(stderr, "lcm_echo: cannot open %s\n", url.c_str());
    return 1;
  }
  lcm_subscription_t* sub = lcm_subscribe(e.lcm, joint_channel.c_str(), &onJointState, &e);
  lcm_subscription_set_queue_capacity(sub, 10000);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::fprintf(stderr, "lcm_echo: live on %s, %s -> %s (%zu-byte answers)\n", url.c_str(), joint_channel.c_str(),
               e.answer_channel.c_str(), e.buf.size());
  while (!g_stop) lcm_handle_timeout(e.lcm, 50);
  std::fprintf(stderr, "lcm_echo: %ld echoed, %ld undecodable\n", e.echoed, e.undecodable);
  lcm_destroy(e.lcm);
  return 0;
}
