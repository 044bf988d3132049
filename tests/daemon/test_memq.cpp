// Integration over a real LCM instance (memq://, in-process): joint states
// published on JOINT_STATE reach the pipeline through the raw subscription,
// and its outputs come back as LCM messages that a subscriber decodes.

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include <lcm/lcm-cpp.hpp>

#include "contactd/live.hpp"
#include "contactd/pipeline.hpp"
#include "contactd_testing/synthetic_scenario.hpp"
#include "daemon_test_support.hpp"

namespace {

using contactd_test::defaultConfig;
namespace ce = contact_estimation;

/// Subscriber on the output channels (the test side may allocate).  Raw C
/// subscriptions that decode here: LCM 1.3.1's typed C++ wrapper trips
/// UBSan in its own header (a member access through a null pointer in
/// LCMMHSubscription::cb_func), which would fail the sanitizer run.
struct Collector {
  std::vector<ce::residual_t> residual;
  std::vector<ce::contact_estimate_t> cpf, pinv;
  std::vector<ce::contactd_status_v2_t> status;
  int particles = 0;
  int undecodable = 0;
  template <typename T>
  void keep(std::vector<T>& v, const lcm_recv_buf_t* rbuf) {
    T m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) != static_cast<int>(rbuf->data_size)) {
      ++undecodable;
      return;
    }
    v.push_back(m);
  }
};

template <typename T, std::vector<T> Collector::*member>
void onMessage(const lcm_recv_buf_t* rbuf, const char* /*channel*/, void* user) {
  auto* c = static_cast<Collector*>(user);
  c->keep(c->*member, rbuf);
}

void onParticles(const lcm_recv_buf_t*, const char*, void* user) { ++static_cast<Collector*>(user)->particles; }

/// A pipeline on memq:// with a collector on its outputs.
struct MemqRig {
  explicit MemqRig(const contactd::DaemonConfig& cfg)
      : lcm("memq://"), sink(lcm.getUnderlyingLCM()), pipeline(cfg, sink) {
    sub = contactd::subscribeJointState(lcm.getUnderlyingLCM(), cfg.channels.joint_state, pipeline,
                                        cfg.input.queue_capacity);
    lcm_t* c = lcm.getUnderlyingLCM();
    lcm_subscribe(c, cfg.channels.residual.c_str(), &onMessage<ce::residual_t, &Collector::residual>, &out);
    lcm_subscribe(c, cfg.channels.cpf.c_str(), &onMessage<ce::contact_estimate_t, &Collector::cpf>, &out);
    lcm_subscribe(c, cfg.channels.pinv.c_str(), &onMessage<ce::contact_estimate_t, &Collector::pinv>, &out);
    lcm_subscribe(c, cfg.channels.status.c_str(), &onMessage<ce::contactd_status_v2_t, &Collector::status>, &out);
    lcm_subscribe(c, cfg.channels.particles.c_str(), &onParticles, &out);
    channel = cfg.channels.joint_state;
  }
  /// Publish one message and dispatch everything it causes.
  void send(const std::vector<std::uint8_t>& m) {
    lcm.publish(channel, m.data(), static_cast<unsigned>(m.size()));
    while (lcm.handleTimeout(0) > 0) {
    }
  }
  lcm::LCM lcm;
  contactd::LcmSink sink;
  contactd::Pipeline pipeline;
  lcm_subscription_t* sub = nullptr;
  Collector out;
  std::string channel;
};

TEST(Memq, EstimatesOfALink6ContactMatchTheTruth) {
  const auto& cfg = defaultConfig();
  contactd_testing::SyntheticConfig sc;
  sc.duration = 7.0;
  sc.onset = 1.0;
  // Tilted about y_6 so that the push has a moment about joint 6's axis:
  // only a link-6 contact explains it.  (Tilted about z_6 as in the paper's
  // scenario, the line of action crosses joint 6's axis and also meets link
  // 5's surface, so a link-5 point explains the residual equally well.)
  sc.tilt_axis_L = contact::Vec3::UnitY();
  const contactd_testing::SyntheticScenario s(*cfg.model, *cfg.surfaces, sc);
  MemqRig rig(cfg);
  ASSERT_TRUE(rig.lcm.good());
  ASSERT_NE(rig.sub, nullptr);
  for (int k = 0; k < s.size(); ++k) rig.send(s.encoded(k));

  const auto& out = rig.out;
  ASSERT_EQ(out.residual.size(), static_cast<std::size_t>(s.size()));
  ASSERT_EQ(out.cpf.size(), static_cast<std::size_t>(s.size()));
  ASSERT_EQ(out.pinv.size(), static_cast<std::size_t>(s.size()));
  EXPECT_GT(out.particles, 10);
  EXPECT_EQ(rig.sink.failures(), 0);

  // No contact reported before the onset.
  int early = 0;
  for (int k = 0; k < 1000; ++k) early += out.residual[static_cast<std::size_t>(k)].in_contact;
  EXPECT_EQ(early, 0);
  // Detected within 50 ms of the onset (20 N ramps up over 0.2 s).
  int detected_at = -1;
  for (int k = 1000; k < s.size() && detected_at < 0; ++k)
    if (out.residual[static_cast<std::size_t>(k)].in_contact) detected_at = k;
  ASSERT_GE(detected_at, 1000);
  EXPECT_LT(detected_at, 1050);

  // Converged: over the last 2 s, the filter's estimate is on link 6 and
  // within 3 cm of the true point.
  int on_link = 0, close = 0, total = 0;
  double worst = 0;
  for (int k = s.size() - 2000; k < s.size(); ++k) {
    const auto& m = out.cpf[static_cast<std::size_t>(k)];
    const auto& t = s.truth(k);
    ASSERT_EQ(m.utime, s.sample(k).utime);
    ++total;
    if (m.num_contacts != 1 || m.contacts[0].link_index != t.link + 1) continue;
    ++on_link;
    const contact::Vec3 p(m.contacts[0].point_base[0], m.contacts[0].point_base[1], m.contacts[0].point_base[2]);
    const double err = (p - t.p_B).norm();
    worst = std::max(worst, err);
    close += err < 0.03 ? 1 : 0;
  }
  std::printf("last 2 s: %d/%d samples on link 6, %d within 3 cm (worst %.4f m)\n", on_link, total, close, worst);
  EXPECT_EQ(on_link, total);
  EXPECT_EQ(close, total);
  // The force: about 20 N pushing into the surface.
  const auto& last = out.cpf.back();
  ASSERT_EQ(last.num_contacts, 1);
  const contact::Vec3 f(last.contacts[0].force_base[0], last.contacts[0].force_base[1], last.contacts[0].force_base[2]);
  EXPECT_NEAR(f.norm(), 20.0, 3.0);
  EXPECT_GT(f.dot(s.truth(s.size() - 1).f_B.normalized()), 15.0);
  EXPECT_EQ(out.cpf.back().contacts[0].link_name, "lwr_link_6");
}

// The simulator's link-6 scenario (tests/data/golden_in.lcmlog: the paper's
// push, 20 N from 0.3 s, computed-torque controlled plant with sensor noise)
// published over memq, the estimates compared with its CONTACT_TRUTH.
TEST(Memq, SimulatedLink6ContactFromTheLogMatchesItsTruth) {
  const auto& cfg = defaultConfig();
  MemqRig rig(cfg);
  std::map<std::int64_t, ce::contact_estimate_t> truth;
  std::int64_t onset = -1;
  {
    lcm::LogFile log(contactd_test::sourcePath("tests/data/golden_in.lcmlog"), "r");
    ASSERT_TRUE(log.good());
    while (const lcm::LogEvent* e = log.readNextEvent()) {
      if (e->channel == contactd::contract::kTruthChannel) {
        ce::contact_estimate_t t;
        ASSERT_EQ(t.decode(e->data, 0, e->datalen), e->datalen);
        if (onset < 0 && t.num_contacts > 0) {
          const double* f = t.contacts[0].force_base;
          if (std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) > 0.0) onset = t.utime;
        }
        truth[t.utime] = t;
      } else if (e->channel == cfg.channels.joint_state) {
        rig.send(std::vector<std::uint8_t>(static_cast<const std::uint8_t*>(e->data),
                                           static_cast<const std::uint8_t*>(e->data) + e->datalen));
      }
    }
  }
  ASSERT_GT(onset, 0);
  ASSERT_EQ(rig.out.cpf.size(), truth.size());
  // From 0.5 s after the onset (the ramp ends at 0.2 s): link 6, within 3 cm.
  int checked = 0, good = 0;
  double worst = 0.0;
  for (const auto& m : rig.out.cpf) {
    if (m.utime < onset + 500000) continue;
    const auto& t = truth.at(m.utime);
    ASSERT_EQ(t.num_contacts, 1);
    ++checked;
    if (m.num_contacts != 1 || m.contacts[0].link_index != t.contacts[0].link_index) continue;
    double d2 = 0;
    for (int k = 0; k < 3; ++k) d2 += std::pow(m.contacts[0].point_base[k] - t.contacts[0].point_base[k], 2);
    worst = std::max(worst, std::sqrt(d2));
    good += std::sqrt(d2) < 0.03 ? 1 : 0;
  }
  std::printf("simulated log: %d samples checked, %d on %s within 3 cm (worst %.4f m)\n", checked, good, "lwr_link_6",
              worst);
  EXPECT_GT(checked, 500);
  EXPECT_EQ(good, checked);
}

TEST(Memq, BadInputOverLcmIsCountedAndTheDaemonGoesOn) {
  const auto& cfg = defaultConfig();
  contactd_testing::SyntheticConfig sc;
  sc.duration = 1.0;
  sc.magnitude = 0.0;
  const contactd_testing::SyntheticScenario s(*cfg.model, *cfg.surfaces, sc);
  MemqRig rig(cfg);
  for (int k = 0; k < 500; ++k) rig.send(s.encoded(k));
  auto g = s.encoded(500);
  std::vector<std::vector<std::uint8_t>> bad;
  bad.emplace_back(g.begin(), g.begin() + 40);                                   // truncated
  bad.push_back(g), bad.back()[0] ^= 1;                                          // fingerprint
  bad.push_back(g), contactd_test::putBigEndian32(bad.back(), 16, 0x80000000u);  // most negative num_joints
  bad.push_back(g), contactd_test::putDouble(bad.back(), contactd_test::valueOffset(7, 1, 4), std::nan(""));
  bad.push_back(g), contactd_test::putDouble(bad.back(), contactd_test::valueOffset(7, 2, 0), 5000.0);
  bad.push_back(s.encoded(10));  // old
  for (const auto& b : bad) rig.send(b);
  for (int k = 500; k < s.size(); ++k) rig.send(s.encoded(k));
  rig.pipeline.publishStatus("stopping");
  while (rig.lcm.handleTimeout(0) > 0) {
  }
  ASSERT_FALSE(rig.out.status.empty());
  const auto& st = rig.out.status.back();
  using R = contactd::RejectReason;
  const auto at = [&](R r) { return st.rejected[static_cast<std::size_t>(r)]; };
  EXPECT_EQ(st.state, "stopping");
  EXPECT_EQ(st.received, s.size() + static_cast<int>(bad.size()));
  EXPECT_EQ(st.accepted, s.size());
  EXPECT_EQ(at(R::kSize), 1);
  EXPECT_EQ(at(R::kFingerprint), 1);
  EXPECT_EQ(at(R::kNumJoints), 1);
  EXPECT_EQ(at(R::kNonFinite), 1);
  EXPECT_EQ(at(R::kTorque), 1);
  EXPECT_EQ(at(R::kLate), 1);
  EXPECT_EQ(rig.out.cpf.size(), static_cast<std::size_t>(s.size()));
}

}  // namespace
