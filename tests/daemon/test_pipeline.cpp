// Pipeline: outputs every cycle, input validation by reason, joint mapping,
// gaps and timeline changes, particles and status cadence.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "contactd/live.hpp"
#include "contactd/pipeline.hpp"
#include "contactd_testing/synthetic_scenario.hpp"
#include "daemon_test_support.hpp"

namespace {

using contactd::RejectReason;
using contactd_test::defaultConfig;
using contactd_test::RecordingSink;
using contactd_test::rejected;

const contactd_testing::SyntheticScenario& contactScenario() {
  static const contactd_testing::SyntheticScenario s = [] {
    contactd_testing::SyntheticConfig sc;
    sc.duration = 3.0;
    sc.onset = 0.5;
    return contactd_testing::SyntheticScenario(*defaultConfig().model, *defaultConfig().surfaces, sc);
  }();
  return s;
}

const contactd_testing::SyntheticScenario& freeScenario() {
  static const contactd_testing::SyntheticScenario s = [] {
    contactd_testing::SyntheticConfig sc;
    sc.duration = 1.0;
    sc.magnitude = 0.0;
    return contactd_testing::SyntheticScenario(*defaultConfig().model, *defaultConfig().surfaces, sc);
  }();
  return s;
}

void feed(contactd::Pipeline& p, const std::vector<std::uint8_t>& m) {
  p.onJointState(m.data(), static_cast<int>(m.size()));
}

void expectCountersAddUp(const contactd::Pipeline& p) {
  const auto& c = p.counters();
  EXPECT_EQ(c.received, c.accepted + c.rejectedTotal());
}

TEST(Pipeline, PublishesEveryChannelEveryCycleWithoutContact) {
  const auto& cfg = defaultConfig();
  const auto& s = freeScenario();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  const int count = 401;
  for (int k = 0; k < count; ++k) feed(p, s.encoded(k));
  EXPECT_EQ(p.counters().accepted, count);
  ASSERT_EQ(sink.residual.size(), static_cast<std::size_t>(count));
  ASSERT_EQ(sink.pinv.size(), static_cast<std::size_t>(count));
  ASSERT_EQ(sink.cpf.size(), static_cast<std::size_t>(count));
  EXPECT_TRUE(sink.particles.empty());
  EXPECT_EQ(sink.undecodable, 0);
  for (int k = 0; k < count; ++k) {
    const auto i = static_cast<std::size_t>(k);
    EXPECT_EQ(sink.residual[i].utime, s.sample(k).utime);
    EXPECT_EQ(sink.residual[i].num_joints, 7);
    EXPECT_EQ(sink.residual[i].in_contact, 0);
    EXPECT_EQ(sink.residual[i].link_index, 0);
    EXPECT_EQ(sink.pinv[i].method, static_cast<int>(contact_estimation::contact_estimate_t::METHOD_PSEUDOINVERSE));
    EXPECT_EQ(sink.pinv[i].num_contacts, 0);
    EXPECT_EQ(sink.cpf[i].method, static_cast<int>(contact_estimation::contact_estimate_t::METHOD_PARTICLE_FILTER));
    EXPECT_EQ(sink.cpf[i].num_contacts, 0);
    EXPECT_EQ(sink.cpf[i].num_alternatives, 0);
    EXPECT_EQ(sink.cpf[i].utime, s.sample(k).utime);
  }
  // The residual stays far below the threshold without contact.
  for (int j = 0; j < 7; ++j) {
    EXPECT_LT(std::abs(sink.residual.back().residual[static_cast<std::size_t>(j)]),
              sink.residual.back().threshold[static_cast<std::size_t>(j)]);
  }
  // Order per sample: residual, pinv, cpf (then particles, status).
  EXPECT_EQ(sink.order[0], cfg.channels.residual);
  EXPECT_EQ(sink.order[1], cfg.channels.pinv);
  EXPECT_EQ(sink.order[2], cfg.channels.cpf);
  // Status at 5 Hz of sample time: samples 0, 200 and 400 of a 1 kHz stream.
  ASSERT_EQ(sink.status.size(), 3u);
  EXPECT_EQ(sink.status[0].utime, s.sample(0).utime);
  EXPECT_EQ(sink.status[1].utime, s.sample(200).utime);
  EXPECT_EQ(sink.status[2].utime, s.sample(400).utime);
  EXPECT_EQ(sink.status[2].received, 401);
  EXPECT_EQ(sink.status[2].accepted, 401);
  EXPECT_EQ(sink.status[2].state, "running");
  EXPECT_EQ(sink.status[2].cycle_us_p50, 0.0);  // no clock: deterministic
  EXPECT_EQ(sink.status[2].num_reasons, contactd::kNumRejectReasons);
}

TEST(Pipeline, ContactIsPublishedWithLinkNamesModesAndParticles) {
  const auto& cfg = defaultConfig();
  const auto& s = contactScenario();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  int active = 0;
  for (int k = 0; k < s.size(); ++k) {
    feed(p, s.encoded(k));
    const auto& out = p.lastOutput();
    const auto& cpf = sink.cpf.back();
    const auto& pinv = sink.pinv.back();
    const auto& res = sink.residual.back();
    EXPECT_EQ(res.in_contact, out.in_contact ? 1 : 0);
    if (out.in_contact) {
      EXPECT_EQ(res.link_index, out.isolated_link + 1);
    }
    if (out.in_contact && out.pinv.valid) {
      ASSERT_EQ(pinv.num_contacts, 1);
      EXPECT_EQ(pinv.contacts[0].link_index, out.pinv.link + 1);
      EXPECT_EQ(pinv.contacts[0].link_name, cfg.model->links[static_cast<std::size_t>(out.pinv.link)].link_name);
      EXPECT_EQ(pinv.contacts[0].probability, 1.0);
      EXPECT_EQ(pinv.contacts[0].spread, 0.0);
      EXPECT_EQ(pinv.condition_number, out.pinv.condition_number);
      EXPECT_EQ(pinv.fit_error, out.pinv.fit_error);
      EXPECT_EQ(pinv.contacts[0].point_base[2], out.pinv.p_B.z());
    }
    if (out.cpf.active && out.cpf.num_modes > 0) {
      ++active;
      ASSERT_EQ(cpf.num_contacts, 1);
      ASSERT_EQ(cpf.num_alternatives, out.cpf.num_modes - 1);
      EXPECT_EQ(cpf.contacts[0].link_index, out.cpf.modes[0].link + 1);
      EXPECT_EQ(cpf.fit_error, out.cpf.modes[0].fit_error);
      EXPECT_EQ(cpf.condition_number, 0.0);
      EXPECT_EQ(cpf.contacts[0].probability, out.cpf.modes[0].probability);
      EXPECT_EQ(cpf.contacts[0].spread, out.cpf.modes[0].spread);
      EXPECT_EQ(cpf.contacts[0].point_link[0], out.cpf.modes[0].p_L.x());
      EXPECT_EQ(cpf.contacts[0].force_base[1], out.cpf.modes[0].f_B.y());
      for (int a = 0; a < cpf.num_alternatives; ++a) {
        const auto& alt = cpf.alternatives[static_cast<std::size_t>(a)];
        EXPECT_EQ(alt.link_index, out.cpf.modes[a + 1].link + 1);
        EXPECT_EQ(alt.probability, out.cpf.modes[a + 1].probability);
        EXPECT_EQ(alt.link_name, cfg.model->links[static_cast<std::size_t>(alt.link_index - 1)].link_name);
      }
    } else {
      EXPECT_EQ(cpf.num_contacts, 0);
    }
  }
  EXPECT_GT(active, 1500);
  // Particles every 50 samples of an active filter, on the estimate's link.
  ASSERT_GE(sink.particles.size(), static_cast<std::size_t>(active / 50));
  EXPECT_LE(sink.particles.size(), static_cast<std::size_t>(active / 50 + 2));
  for (const auto& m : sink.particles) {
    EXPECT_GT(m.num_particles, 0);
    EXPECT_LE(m.num_particles, cfg.estimator.cpf.num_particles);
    EXPECT_GE(m.link_index, 1);
    EXPECT_LE(m.link_index, 7);
    double wsum = 0;
    for (double w : m.weight) {
      EXPECT_GE(w, 0.0);
      wsum += w;
    }
    EXPECT_GT(wsum, 0.0);
  }
  const auto& last = sink.status.back();
  EXPECT_EQ(last.in_contact, 1);
  EXPECT_EQ(last.filter_active, 1);
  EXPECT_EQ(last.num_particles, cfg.estimator.cpf.num_particles);
}

/// A bad message of some kind, made from a good one.
struct BadCase {
  const char* name;
  RejectReason reason;
  std::vector<std::uint8_t> (*make)(const std::vector<std::uint8_t>& good, std::int64_t next_utime);
};

std::vector<std::uint8_t> withValue(std::vector<std::uint8_t> m, int a, int j, double v) {
  contactd_test::putDouble(m, contactd_test::valueOffset(7, a, j), v);
  return m;
}

const BadCase kBadCases[] = {
    {"empty", RejectReason::kSize, [](const auto&, std::int64_t) { return std::vector<std::uint8_t>(); }},
    {"short_of_fingerprint", RejectReason::kSize,
     [](const auto& g, std::int64_t) { return std::vector<std::uint8_t>(g.begin(), g.begin() + 5); }},
    {"wrong_fingerprint", RejectReason::kFingerprint,
     [](const auto& g, std::int64_t) {
       auto m = g;
       m[3] ^= 0x10;
       return m;
     }},
    {"truncated_header", RejectReason::kSize,
     [](const auto& g, std::int64_t) { return std::vector<std::uint8_t>(g.begin(), g.begin() + 18); }},
    {"truncated_arrays", RejectReason::kSize,
     [](const auto& g, std::int64_t) { return std::vector<std::uint8_t>(g.begin(), g.end() - 8); }},
    {"trailing_bytes", RejectReason::kSize,
     [](const auto& g, std::int64_t) {
       auto m = g;
       m.push_back(0);
       return m;
     }},
    {"negative_num_joints", RejectReason::kNumJoints,
     [](const auto& g, std::int64_t) {
       auto m = g;
       contactd_test::putBigEndian32(m, 16, 0xffffffffu);  // -1
       return m;
     }},
    {"huge_num_joints", RejectReason::kNumJoints,
     [](const auto& g, std::int64_t) {
       auto m = g;
       contactd_test::putBigEndian32(m, 16, 0x7fffffffu);
       return m;
     }},
    {"six_joints", RejectReason::kNumJoints,
     [](const auto& g, std::int64_t) {
       // A consistent 6-joint message: wrong robot.
       contact::VecN q = contact::VecN::Zero(6);
       auto m = contactd_testing::encodeJointState(1, q, q, q);
       (void)g;
       return m;
     }},
    {"nan_position", RejectReason::kNonFinite,
     [](const auto& g, std::int64_t) { return withValue(g, 0, 2, std::numeric_limits<double>::quiet_NaN()); }},
    {"inf_torque", RejectReason::kNonFinite,
     [](const auto& g, std::int64_t) { return withValue(g, 2, 6, -std::numeric_limits<double>::infinity()); }},
    {"nan_velocity", RejectReason::kNonFinite,
     [](const auto& g, std::int64_t) { return withValue(g, 1, 0, std::numeric_limits<double>::quiet_NaN()); }},
    {"beyond_joint_limit", RejectReason::kJointLimit,
     [](const auto& g, std::int64_t) { return withValue(g, 0, 1, 2.0944 + 0.2 + 0.01); }},
    {"velocity_too_high", RejectReason::kVelocity,
     [](const auto& g, std::int64_t) { return withValue(g, 1, 3, -10.5); }},
    {"torque_too_high", RejectReason::kTorque, [](const auto& g, std::int64_t) { return withValue(g, 2, 1, 1000.5); }},
    {"utime_repeated", RejectReason::kDuplicate,
     [](const auto& g, std::int64_t next) {
       auto m = g;
       contactd_test::putUtime(m, next - 1000);  // = the last accepted one
       return m;
     }},
    {"utime_backwards", RejectReason::kLate,
     [](const auto& g, std::int64_t next) {
       auto m = g;
       contactd_test::putUtime(m, next - 5000);
       return m;
     }},
    {"utime_beyond_2_62", RejectReason::kTime,
     [](const auto& g, std::int64_t) {
       auto m = g;
       contactd_test::putUtime(m, std::int64_t{1} << 62);
       return m;
     }},
    {"utime_negative", RejectReason::kTime,
     [](const auto& g, std::int64_t) {
       auto m = g;
       contactd_test::putUtime(m, -5);
       return m;
     }},
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class PipelineBadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(PipelineBadInput, IsCountedByReasonAndTheStreamGoesOn) {
  const BadCase& bad = GetParam();
  const auto& cfg = defaultConfig();
  const auto& s = contactScenario();  // in contact from 0.5 s: the filter is running
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  const int before = 1200;
  for (int k = 0; k < before; ++k) feed(p, s.encoded(k));
  ASSERT_TRUE(p.lastOutput().cpf.active);
  // The bad message, three times, between good samples.
  for (int rep = 0; rep < 3; ++rep) {
    const int k = before + rep;
    const auto m = bad.make(s.encoded(k), s.sample(k).utime);
    const std::size_t outputs_before = sink.order.size();
    p.onJointState(m.empty() ? nullptr : m.data(), static_cast<int>(m.size()));
    EXPECT_EQ(sink.order.size(), outputs_before) << "a rejected message published something";
    feed(p, s.encoded(k));
    EXPECT_EQ(p.lastUtime(), s.sample(k).utime);
  }
  EXPECT_EQ(rejected(p, bad.reason), 3) << bad.name;
  EXPECT_EQ(p.counters().rejectedTotal(), 3);
  EXPECT_EQ(p.counters().accepted, before + 3);
  EXPECT_EQ(p.counters().resets, 0);
  expectCountersAddUp(p);
  // The following good samples are processed as if nothing had happened.
  for (int k = before + 3; k < before + 300; ++k) feed(p, s.encoded(k));
  EXPECT_EQ(p.counters().accepted, before + 300);
  EXPECT_TRUE(p.lastOutput().in_contact);
  EXPECT_TRUE(p.lastOutput().cpf.active);
  p.publishStatus("stopping");
  const auto& st = sink.status.back();
  EXPECT_EQ(st.state, "stopping");
  EXPECT_EQ(st.received, before + 303);
  EXPECT_EQ(st.rejected[static_cast<std::size_t>(bad.reason)], 3);
  EXPECT_EQ(st.reject_reason[static_cast<std::size_t>(bad.reason)], contactd::rejectReasonName(bad.reason));
}

INSTANTIATE_TEST_SUITE_P(AllKinds, PipelineBadInput, ::testing::ValuesIn(kBadCases),
                         [](const auto& case_info) { return std::string(case_info.param.name); });

TEST(Pipeline, NullAndNegativeSizesAreRejected) {
  const auto& cfg = defaultConfig();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  p.onJointState(nullptr, 0);
  p.onJointState(nullptr, 188);
  const auto& good = freeScenario().encoded(0);
  p.onJointState(good.data(), -1);
  EXPECT_EQ(rejected(p, RejectReason::kSize), 3);
  EXPECT_TRUE(sink.order.empty());
  expectCountersAddUp(p);
}

TEST(Pipeline, WithinTheLimitMarginIsAccepted) {
  const auto& cfg = defaultConfig();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  auto m = withValue(freeScenario().encoded(0), 0, 1, 2.0944 + 0.19);
  feed(p, m);
  EXPECT_EQ(p.counters().accepted, 1);
}

TEST(Pipeline, AppliesTheJointMappingBeforeTheCore) {
  const auto& base = defaultConfig();
  contactd::DaemonConfig mapped = base;
  mapped.mapping.sign[1] = -1.0;
  mapped.mapping.sign[5] = -1.0;
  mapped.mapping.offset[3] = 0.5;
  mapped.mapping.offset[5] = -0.25;
  const auto& s = contactScenario();
  RecordingSink sink_a(base.channels), sink_b(mapped.channels);
  contactd::Pipeline a(base, sink_a), b(mapped, sink_b);
  for (int k = 0; k < 1500; ++k) {
    const auto& x = s.sample(k);
    contact::VecN q = x.q, qd = x.qd, tau = x.tau;
    for (int j = 0; j < 7; ++j) {  // message convention: q_msg = (q_urdf - offset) / sign
      q[j] = (x.q[j] - mapped.mapping.offset[j]) * mapped.mapping.sign[j];
      qd[j] = x.qd[j] * mapped.mapping.sign[j];
      tau[j] = x.tau[j] * mapped.mapping.sign[j];
    }
    feed(a, s.encoded(k));
    feed(b, contactd_testing::encodeJointState(x.utime, q, qd, tau));
  }
  EXPECT_EQ(b.counters().accepted, 1500);
  ASSERT_TRUE(a.lastOutput().in_contact);
  for (int j = 0; j < 7; ++j) EXPECT_NEAR(b.lastOutput().residual[j], a.lastOutput().residual[j], 1e-9) << j;
  EXPECT_EQ(b.lastOutput().isolated_link, a.lastOutput().isolated_link);
}

TEST(Pipeline, JointLimitsAreCheckedAfterTheMapping) {
  contactd::DaemonConfig mapped = defaultConfig();
  mapped.mapping.offset[1] = 1.0;  // q_urdf = q_msg + 1
  RecordingSink sink(mapped.channels);
  contactd::Pipeline p(mapped, sink);
  // q_msg 1.2 -> q_urdf 2.2: inside 2.0944 + 0.2.  q_msg 1.4 -> 2.4: beyond.
  feed(p, withValue(freeScenario().encoded(0), 0, 1, 1.2));
  auto m = withValue(freeScenario().encoded(1), 0, 1, 1.4);
  feed(p, m);
  EXPECT_EQ(p.counters().accepted, 1);
  EXPECT_EQ(rejected(p, RejectReason::kJointLimit), 1);
}

TEST(Pipeline, AGapRestartsTheEstimatorAndTheStatusSaysSo) {
  const auto& cfg = defaultConfig();
  const auto& s = contactScenario();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  for (int k = 0; k < 1200; ++k) {
    const auto& m = s.encoded(k);
    p.onJointState(m.data(), static_cast<int>(m.size()), s.sample(k).utime);
  }
  ASSERT_TRUE(p.lastOutput().cpf.active);
  // 0.1 s without samples (> input.max_gap 0.05 s), seen by the receive
  // clock too: a pause, not a sample from the future.
  const auto& m = s.encoded(1300);
  p.onJointState(m.data(), static_cast<int>(m.size()), s.sample(1300).utime);
  EXPECT_TRUE(p.lastOutput().restarted);
  EXPECT_FALSE(p.lastOutput().in_contact);
  EXPECT_FALSE(p.lastOutput().cpf.active);
  EXPECT_EQ(p.counters().resets, 1);
  EXPECT_EQ(sink.cpf.back().num_contacts, 0);
  // A pause shorter than max_gap is not a gap.
  for (int k = 1301; k < 1700; ++k) feed(p, s.encoded(k));
  feed(p, s.encoded(1740));  // 40 ms
  EXPECT_EQ(p.counters().resets, 1);
  // The next periodic status reports the gap once, then "running" again.
  bool saw_gap = false;
  for (const auto& st : sink.status) saw_gap = saw_gap || (st.state == "gap" && st.resets == 1);
  EXPECT_TRUE(saw_gap);
  EXPECT_EQ(sink.status.back().state, "running");
  // The estimator found the contact again after the restart.
  for (int k = 1741; k < s.size(); ++k) feed(p, s.encoded(k));
  EXPECT_TRUE(p.lastOutput().in_contact);
}

TEST(Pipeline, ANewTimelineIsTakenAfterEnoughIncreasingSamples) {
  auto cfg = defaultConfig();
  cfg.input.timeline_confirm = 100;
  const auto& s = freeScenario();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  for (int k = 500; k < 800; ++k) feed(p, s.encoded(k));
  // The source restarts its clock: samples 0.. again.
  for (int k = 0; k < 99; ++k) feed(p, s.encoded(k));
  EXPECT_EQ(rejected(p, RejectReason::kLate), 99);
  EXPECT_EQ(p.counters().resets, 0);
  feed(p, s.encoded(99));
  EXPECT_EQ(p.counters().resets, 1);
  EXPECT_EQ(p.counters().timelines, 1);
  EXPECT_EQ(p.lastUtime(), s.sample(99).utime);
  for (int k = 100; k < 350; ++k) feed(p, s.encoded(k));
  EXPECT_EQ(p.counters().accepted, 300 + 251);
  EXPECT_EQ(rejected(p, RejectReason::kLate), 99);
  expectCountersAddUp(p);
  // The status schedule restarted with the timeline: a "gap" status at once,
  // then one every 200 ms of the new clock (not "waiting", not silence).
  ASSERT_FALSE(sink.status.empty());
  int gap_at = -1;
  for (std::size_t i = 0; i < sink.status.size(); ++i)
    if (sink.status[i].state == "gap") gap_at = static_cast<int>(i);
  ASSERT_GE(gap_at, 0);
  EXPECT_EQ(sink.status[static_cast<std::size_t>(gap_at)].utime, s.sample(99).utime);
  EXPECT_EQ(sink.status.back().state, "running");
  EXPECT_EQ(sink.status.back().utime, s.sample(299).utime);  // the next one, 200 ms after the gap
  for (const auto& st : sink.status) EXPECT_NE(st.state, "waiting");
}

TEST(Pipeline, RepeatedOldSamplesNeverStartANewTimeline) {
  const auto& cfg = defaultConfig();
  const auto& s = freeScenario();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  for (int k = 500; k < 600; ++k) feed(p, s.encoded(k));
  for (int r = 0; r < 500; ++r) feed(p, s.encoded(10));
  EXPECT_EQ(rejected(p, RejectReason::kLate), 500);
  EXPECT_EQ(p.counters().resets, 0);
}

/// The contact scenario's first `samples` through a pipeline timed by the monotonic clock.
void feedTimed(contactd::Sink& sink, int samples) {
  contactd::PipelineOptions opt;
  opt.clock = &contactd::monotonicNanoseconds;
  contactd::Pipeline p(defaultConfig(), sink, opt);
  for (int k = 0; k < samples; ++k) feed(p, contactScenario().encoded(k));
}

TEST(Pipeline, TimedStatusReportsCycleTimes) {
  RecordingSink sink(defaultConfig().channels);
  feedTimed(sink, 1000);
  ASSERT_GE(sink.status.size(), 5u);
  const auto& st = sink.status.back();
  EXPECT_GT(st.cycle_us_p50, 0.0);
  EXPECT_GE(st.cycle_us_p99, st.cycle_us_p50);
  EXPECT_GE(st.cycle_us_max, st.cycle_us_p99);
  EXPECT_LT(st.cycle_us_p50, 1e5);  // 0.1 s: a unit error, not a slow machine
}

/// Notes, at each publish, whether the pipeline's filter was already active.
class WhenSink : public RecordingSink {
 public:
  using RecordingSink::RecordingSink;
  void publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t utime) override {
    RecordingSink::publish(channel, data, size, utime);
    filter_active.push_back(pipeline != nullptr && pipeline->estimator().filter().active());
    if (spin_ns > 0 && channel == spin_channel) {
      const std::int64_t until = contactd::monotonicNanoseconds() + spin_ns;
      while (contactd::monotonicNanoseconds() < until) {
      }
    }
  }
  const contactd::Pipeline* pipeline = nullptr;
  std::vector<bool> filter_active;
  std::string spin_channel;
  std::int64_t spin_ns = 0;
};

TEST(Pipeline, TheDetectionAndPinvGoOutBeforeTheFilterRuns) {
  const auto& cfg = defaultConfig();
  const auto& s = contactScenario();
  WhenSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  sink.pipeline = &p;
  int starts = 0;
  bool was_active = false;
  for (int k = 0; k < s.size(); ++k) {
    const std::size_t first = sink.order.size();
    feed(p, s.encoded(k));
    // Every sample's messages in the contract's order.
    ASSERT_GE(sink.order.size(), first + 3) << k;
    EXPECT_EQ(sink.order[first], cfg.channels.residual) << k;
    EXPECT_EQ(sink.order[first + 1], cfg.channels.pinv) << k;
    EXPECT_EQ(sink.order[first + 2], cfg.channels.cpf) << k;
    for (std::size_t i = first + 3; i < sink.order.size(); ++i)
      EXPECT_TRUE(sink.order[i] == cfg.channels.particles || sink.order[i] == cfg.channels.status) << k;
    const bool active = p.lastOutput().cpf.active;
    if (active && !was_active) {
      // The sample that starts the filter: the detection (in contact) and
      // pseudoinversion were published before the start.
      ++starts;
      EXPECT_EQ(sink.residual.back().in_contact, 1) << k;
      EXPECT_EQ(sink.pinv.back().num_contacts, 1) << k;
      EXPECT_FALSE(sink.filter_active[first]) << "CONTACT_RESIDUAL after the filter ran, sample " << k;
      EXPECT_FALSE(sink.filter_active[first + 1]) << "CONTACT_PINV after the filter ran, sample " << k;
      EXPECT_TRUE(sink.filter_active[first + 2]) << k;
    }
    was_active = active;
  }
  EXPECT_EQ(starts, 1);
}

TEST(Pipeline, PublishingInsideTheStepIsNotCountedAsTheCycle) {
  const auto& cfg = defaultConfig();
  WhenSink sink(cfg.channels);
  sink.spin_channel = cfg.channels.residual;
  sink.spin_ns = 5000000;  // a sink that takes 5 ms to publish the detection
  feedTimed(sink, 250);
  ASSERT_GE(sink.status.size(), 1u);
  const auto& st = sink.status.back();
  EXPECT_GT(st.cycle_us_p50, 0.0);
  // Counted, every cycle would take 5 ms or more.
  EXPECT_LT(st.cycle_us_p50, 2500.0);
}

TEST(Pipeline, WaitingUntilTheFirstAcceptedSample) {
  const auto& cfg = defaultConfig();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  EXPECT_STREQ(p.state(), "waiting");
  p.publishStatus(p.state());
  ASSERT_EQ(sink.status.size(), 1u);
  EXPECT_EQ(sink.status[0].state, "waiting");
  EXPECT_EQ(sink.status[0].received, 0);
  EXPECT_EQ(sink.status[0].in_contact, 0);
}

}  // namespace
