// libFuzzer target: arbitrary bytes as a JOINT_STATE message into
// Pipeline::onJointState, between valid samples, with a counting sink.
//
// Per input, on a fresh pipeline: a valid sample, the input twice (the second
// time it can only be a repeat), then a valid sample after the latest
// accepted time.  Checked every time (abort otherwise): received == accepted
// + sum(rejected), the input is rejected the second time if it was accepted
// the first, the following good sample is accepted, every published message
// has a known channel and a positive size.
//
// The configuration is $CONTACTD_FUZZ_CONFIG, else the source tree's
// config/lwr4plus.yaml.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "contactd/config.hpp"
#include "contactd/pipeline.hpp"
#include "contactd_testing/synthetic_scenario.hpp"

namespace {

class CountingSink : public contactd::Sink {
 public:
  explicit CountingSink(const contactd::Channels& ch) : ch_(ch) {}
  void publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t) override {
    const bool known = channel == ch_.residual || channel == ch_.pinv || channel == ch_.cpf ||
                       channel == ch_.particles || channel == ch_.status;
    if (!known || size <= 0 || data == nullptr) {
      std::fprintf(stderr, "fuzz: bad publish on '%s' (%d bytes)\n", channel.c_str(), size);
      std::abort();
    }
    ++messages;
  }
  long messages = 0;

 private:
  const contactd::Channels& ch_;
};

struct World {
  contactd::DaemonConfig cfg;
  std::unique_ptr<contactd_testing::SyntheticScenario> scenario;
};

const World& world() {
  static const World w = [] {
    World x;
    const char* env = std::getenv("CONTACTD_FUZZ_CONFIG");
    x.cfg = contactd::loadConfig(env ? env : CONTACT_SOURCE_DIR "/config/lwr4plus.yaml");
    contactd_testing::SyntheticConfig sc;
    sc.duration = 0.01;
    sc.magnitude = 0.0;
    x.scenario = std::make_unique<contactd_testing::SyntheticScenario>(*x.cfg.model, *x.cfg.surfaces, sc);
    return x;
  }();
  return w;
}

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: check failed: %s\n", what);
    std::abort();
  }
}

void checkCounters(const contactd::Pipeline& p) {
  const auto& c = p.counters();
  check(c.received == c.accepted + c.rejectedTotal(), "received == accepted + sum(rejected)");
}

}  // namespace

// Load the model and its surfaces before fuzzing starts: under the
// sanitizers that takes longer than libFuzzer's per-input timeout.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  world();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const World& w = world();
  CountingSink sink(w.cfg.channels);
  contactd::Pipeline p(w.cfg, sink);
  const auto& first = w.scenario->encoded(0);
  p.onJointState(first.data(), static_cast<int>(first.size()));
  check(p.counters().accepted == 1, "the first valid sample is accepted");
  const int len = size > 1 << 20 ? 1 << 20 : static_cast<int>(size);

  p.onJointState(data, len);
  checkCounters(p);
  const std::int64_t accepted_once = p.counters().accepted;
  p.onJointState(data, len);
  checkCounters(p);
  check(p.counters().accepted == accepted_once, "an accepted message is rejected when it comes again");

  // A valid sample after whatever was accepted goes through.
  const std::int64_t last = p.lastUtime();
  if (last < (std::int64_t{1} << 62) - 1000) {  // beyond: rejected by design
    const auto& s = w.scenario->sample(1);
    const auto next = contactd_testing::encodeJointState(last + 1000, s.q, s.qd, s.tau);
    const std::int64_t before = p.counters().accepted;
    p.onJointState(next.data(), static_cast<int>(next.size()));
    check(p.counters().accepted == before + 1, "the following good sample is accepted");
  }
  p.publishStatus("stopping");
  checkCounters(p);
  return 0;
}
