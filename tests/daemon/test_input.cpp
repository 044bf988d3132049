// The input contract: parseJointState (pure), message authentication, and
// the InputGate's source lock and timeline rules, alone and through the
// pipeline under the attacks found by the reliability review.

#include <gtest/gtest.h>
#include <openssl/hmac.h>

#include <cstring>
#include <string>
#include <vector>

#include "contactd/input.hpp"
#include "contactd/pipeline.hpp"
#include "contactd_testing/synthetic_scenario.hpp"
#include "daemon_test_support.hpp"

namespace {

using contactd::InputGate;
using contactd::MessageAuthenticator;
using contactd::ParsedSample;
using contactd::RejectReason;
using contactd_test::defaultConfig;
using contactd_test::RecordingSink;
using contactd_test::rejected;
using contactd_testing::encodedV2;

std::vector<std::uint8_t> bytes(const std::string& s) { return std::vector<std::uint8_t>(s.begin(), s.end()); }

const contactd_testing::SyntheticScenario& freeScenario() {
  static const contactd_testing::SyntheticScenario s = [] {
    contactd_testing::SyntheticConfig sc;
    sc.duration = 2.0;
    sc.magnitude = 0.0;
    return contactd_testing::SyntheticScenario(*defaultConfig().model, *defaultConfig().surfaces, sc);
  }();
  return s;
}

// The daemon's own spec of the default config (no key, joint_state_t allowed).
contactd::InputSpec specFor(const contactd::DaemonConfig& cfg) { return contactd::makeInputSpec(cfg); }

// --- authentication -----------------------------------------------------------

TEST(MessageAuthenticator, MatchesOpenSslHmacOverChannelZeroAndData) {
  for (const std::string& key : {std::string("0123456789abcdef"), std::string(100, 'k'), std::string("k")}) {
    const std::string channel = contactd::contract::kJointStateChannel;
    const std::vector<std::uint8_t> data = bytes("any message bytes \x01\x02\x03");
    const MessageAuthenticator auth(bytes(key), channel);
    std::uint8_t ours[32];
    auth.tag(data.data(), data.size(), ours);
    std::vector<std::uint8_t> all = bytes(channel);
    all.push_back(0);
    all.insert(all.end(), data.begin(), data.end());
    unsigned char ref[32];
    unsigned int len = 0;
    HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()), all.data(), all.size(), ref, &len);
    ASSERT_EQ(len, 32u);
    EXPECT_EQ(0, std::memcmp(ours, ref, 32)) << "key length " << key.size();
    EXPECT_TRUE(auth.verify(data.data(), data.size(), ref));
    ref[31] ^= 1;
    EXPECT_FALSE(auth.verify(data.data(), data.size(), ref));
  }
}

TEST(ParseJointState, V2WithAndWithoutMac) {
  const auto& cfg = defaultConfig();
  const auto& s = freeScenario();
  auto spec = specFor(cfg);
  ParsedSample out;
  out.resize(cfg.model->n());
  const auto plain = encodedV2(s, 10, 42, 7);
  ASSERT_EQ(static_cast<int>(plain.size()), contactd::jointStateV2Size(cfg.model->n(), 0));
  ASSERT_EQ(contactd::parseJointState(plain.data(), static_cast<int>(plain.size()), spec, &out), RejectReason::kNone);
  EXPECT_TRUE(out.sourced);
  EXPECT_EQ(out.source_id, 42);
  EXPECT_EQ(out.sequence, 7);
  EXPECT_EQ(out.sample.utime, s.sample(10).utime);
  EXPECT_EQ(out.sample.tau, s.sample(10).tau);
  EXPECT_FALSE(out.authenticated);

  spec.auth = MessageAuthenticator(bytes("a key of sixteen+ bytes"), cfg.channels.joint_state);
  const auto legacy = s.encoded(10);
  EXPECT_EQ(contactd::parseJointState(legacy.data(), static_cast<int>(legacy.size()), spec, &out), RejectReason::kAuth);
  EXPECT_EQ(contactd::parseJointState(plain.data(), static_cast<int>(plain.size()), spec, &out), RejectReason::kAuth);
  const auto signed_msg = encodedV2(s, 10, 42, 7, &spec.auth);
  ASSERT_EQ(static_cast<int>(signed_msg.size()), contactd::jointStateV2Size(cfg.model->n(), 32));
  EXPECT_EQ(contactd::parseJointState(signed_msg.data(), static_cast<int>(signed_msg.size()), spec, &out),
            RejectReason::kNone);
  EXPECT_TRUE(out.authenticated);
  // One flipped bit anywhere in the covered part: refused.
  for (std::size_t at : {std::size_t{9}, std::size_t{20}, std::size_t{30}, std::size_t{100}}) {
    auto bad = signed_msg;
    bad[at] ^= 0x10;
    EXPECT_EQ(contactd::parseJointState(bad.data(), static_cast<int>(bad.size()), spec, &out), RejectReason::kAuth)
        << "byte " << at;
  }
  // Another key, or the same message meant for another channel: refused.
  const MessageAuthenticator other(bytes("a key of sixteen+ bytes"), "OTHER_CHANNEL");
  const auto rerouted = encodedV2(s, 10, 42, 7, &other);
  EXPECT_EQ(contactd::parseJointState(rerouted.data(), static_cast<int>(rerouted.size()), spec, &out),
            RejectReason::kAuth);
}

TEST(ParseJointState, SourceRulesAndMacLength) {
  const auto& cfg = defaultConfig();
  const auto& s = freeScenario();
  auto spec = specFor(cfg);
  ParsedSample out;
  out.resize(cfg.model->n());
  const auto zero_source = encodedV2(s, 1, 0, 1);
  EXPECT_EQ(contactd::parseJointState(zero_source.data(), static_cast<int>(zero_source.size()), spec, &out),
            RejectReason::kUnsourced);
  const auto zero_sequence = encodedV2(s, 1, 5, 0);
  EXPECT_EQ(contactd::parseJointState(zero_sequence.data(), static_cast<int>(zero_sequence.size()), spec, &out),
            RejectReason::kUnsourced);
  const auto legacy = s.encoded(1);
  EXPECT_EQ(contactd::parseJointState(legacy.data(), static_cast<int>(legacy.size()), spec, &out), RejectReason::kNone);
  spec.require_source = true;
  EXPECT_EQ(contactd::parseJointState(legacy.data(), static_cast<int>(legacy.size()), spec, &out),
            RejectReason::kUnsourced);
  // mac_length other than 0/32, or not matching the size.
  auto bad = encodedV2(s, 1, 5, 1);
  const std::size_t at = bad.size() - 4;
  contactd_test::putBigEndian32(bad, at, 7);
  EXPECT_EQ(contactd::parseJointState(bad.data(), static_cast<int>(bad.size()), spec, &out), RejectReason::kSize);
  contactd_test::putBigEndian32(bad, at, 32);
  EXPECT_EQ(contactd::parseJointState(bad.data(), static_cast<int>(bad.size()), spec, &out), RejectReason::kSize);
  contactd_test::putBigEndian32(bad, at, 0x80000000u);
  EXPECT_EQ(contactd::parseJointState(bad.data(), static_cast<int>(bad.size()), spec, &out), RejectReason::kSize);
}

TEST(ParseJointState, TorqueOffsetIsSubtractedAfterTheSign) {
  const auto& cfg = defaultConfig();
  const auto& s = freeScenario();
  auto spec = specFor(cfg);
  spec.sign[1] = -1.0;
  spec.torque_offset[1] = 0.4;
  ParsedSample out;
  out.resize(cfg.model->n());
  const auto m = s.encoded(5);
  ASSERT_EQ(contactd::parseJointState(m.data(), static_cast<int>(m.size()), spec, &out), RejectReason::kNone);
  EXPECT_DOUBLE_EQ(out.sample.tau[1], -s.sample(5).tau[1] - 0.4);
  EXPECT_DOUBLE_EQ(out.sample.tau[0], s.sample(5).tau[0]);
}

TEST(PipelineTorqueOffset, ASensorOffsetIsAContactUnlessConfigured) {
  // The contact-free run with a 0.5 N m offset on joint 2's sensor.
  const auto& s = freeScenario();
  const auto flagged = [&](const contactd::DaemonConfig& cfg) {
    RecordingSink sink(cfg.channels);
    contactd::Pipeline p(cfg, sink);
    int in_contact = 0;
    for (int k = 0; k < s.size(); ++k) {
      contact::JointSample x = s.sample(k);
      x.tau[1] += 0.5;
      const auto m = contactd_testing::encodeJointState(x.utime, x.q, x.qd, x.tau);
      p.onJointState(m.data(), static_cast<int>(m.size()), x.utime);
      in_contact += p.lastOutput().in_contact ? 1 : 0;
    }
    return in_contact;
  };
  auto cfg = defaultConfig();
  EXPECT_GT(flagged(cfg), s.size() / 2);
  cfg.mapping.torque_offset = contact::VecN::Zero(cfg.model->n());
  cfg.mapping.torque_offset[1] = 0.5;
  EXPECT_EQ(flagged(cfg), 0);
}

// --- the gate alone --------------------------------------------------------------

ParsedSample sampleAt(std::int64_t utime, std::int64_t source = 0, std::int64_t seq = 0) {
  ParsedSample p;
  p.resize(1);
  p.sample.utime = utime;
  p.sourced = source != 0;
  p.source_id = source;
  p.sequence = seq;
  return p;
}

TEST(InputGate, OneFutureSampleNeverTakesTheTimeline) {
  InputGate gate(50000, 5000, 20);
  bool restart = false;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(gate.admit(sampleAt(1000 * k), 1000 * k, &restart), RejectReason::kNone);
  for (const std::int64_t future : {std::int64_t{1000000000000}, (std::int64_t{1} << 62) - 1}) {
    EXPECT_EQ(gate.admit(sampleAt(future), 100000, &restart), RejectReason::kTimeline);
  }
  for (int k = 100; k < 200; ++k) {
    EXPECT_EQ(gate.admit(sampleAt(1000 * k), 1000 * k, &restart), RejectReason::kNone) << k;
    EXPECT_FALSE(restart);
  }
  EXPECT_EQ(gate.timelines(), 0);
}

TEST(InputGate, AJumpConfirmedByItsOwnRunIsTaken) {
  InputGate gate(50000, 5000, 20);
  bool restart = false;
  for (int k = 0; k < 100; ++k) gate.admit(sampleAt(1000 * k), InputGate::kUnknownReceiveTime, &restart);
  // The source's clock steps 1000 s ahead and goes on from there.
  const std::int64_t t0 = 1000000000;
  for (int k = 0; k < 19; ++k)
    EXPECT_EQ(gate.admit(sampleAt(t0 + 1000 * k), InputGate::kUnknownReceiveTime, &restart), RejectReason::kTimeline);
  EXPECT_EQ(gate.admit(sampleAt(t0 + 19000), InputGate::kUnknownReceiveTime, &restart), RejectReason::kNone);
  EXPECT_TRUE(restart);
  EXPECT_EQ(gate.timelines(), 1);
  EXPECT_EQ(gate.lastUtime(), t0 + 19000);
}

TEST(InputGate, ASampleAheadOfTheReceiveClockWaitsForConfirmation) {
  InputGate gate(50000, 5000, 20);
  bool restart = false;
  for (int k = 0; k < 100; ++k) gate.admit(sampleAt(1000 * k + 300), 1000 * k, &restart);
  // 20 ms ahead of its arrival (within max_gap, beyond max_lead): refused.
  EXPECT_EQ(gate.admit(sampleAt(100000 + 20000), 100000, &restart), RejectReason::kTimeline);
  // Jitter within max_lead: accepted.
  EXPECT_EQ(gate.admit(sampleAt(100000 + 4000), 100100, &restart), RejectReason::kNone);
  // Late arrival (transport delay) of the next ones: accepted.
  EXPECT_EQ(gate.admit(sampleAt(105000), 115000, &restart), RejectReason::kNone);
}

TEST(InputGate, APauseSeenByTheReceiveClockIsAcceptedAtOnce) {
  InputGate gate(50000, 5000, 20);
  bool restart = false;
  for (int k = 0; k < 10; ++k) gate.admit(sampleAt(1000 * k), 1000 * k, &restart);
  // 300 ms of silence on both clocks: a pause (the estimator restarts itself on the gap).
  EXPECT_EQ(gate.admit(sampleAt(309000), 309000, &restart), RejectReason::kNone);
  EXPECT_FALSE(restart);
  // Silence of 300 ms, but a sample stamped 1000 s ahead: not a pause.
  EXPECT_EQ(gate.admit(sampleAt(1000000000), 609000, &restart), RejectReason::kTimeline);
}

TEST(InputGate, SecondSourceIsRefusedWhileTheFirstIsAliveAndTakenAfterItFellSilent) {
  InputGate gate(50000, 5000, 20);
  bool restart = false;
  std::int64_t seq = 0;
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(gate.admit(sampleAt(1000 * k, 11, ++seq), 1000 * k, &restart), RejectReason::kNone);
    EXPECT_EQ(gate.admit(sampleAt(1000 * k + 500, 22, k + 1), 1000 * k + 500, &restart), RejectReason::kOtherSource);
  }
  EXPECT_EQ(gate.sourceId(), 11);
  // Source 11 stops; 22 goes on: after max_gap of silence and 20 samples it is taken.
  int taken_at = -1;
  for (int k = 100; k < 200 && taken_at < 0; ++k) {
    const RejectReason r = gate.admit(sampleAt(1000 * k + 500, 22, k + 1), 1000 * k + 500, &restart);
    if (r == RejectReason::kNone) taken_at = k;
  }
  // The last accepted at 99 ms: source 22's sample at 149.5 ms is the first
  // after 50 ms of silence, the 20th candidate is at 168.5 ms.
  EXPECT_EQ(taken_at, 168);
  EXPECT_TRUE(restart);
  EXPECT_EQ(gate.sourceId(), 22);
  EXPECT_EQ(gate.sourceChanges(), 1);
}

TEST(InputGate, DuplicatesLateAndSequenceGapsAreTold) {
  InputGate gate(50000, 5000, 20);
  bool restart = false;
  gate.admit(sampleAt(1000, 5, 1), 1000, &restart);
  EXPECT_EQ(gate.admit(sampleAt(2000, 5, 1), 2000, &restart), RejectReason::kDuplicate);
  EXPECT_EQ(gate.admit(sampleAt(1000, 5, 2), 2000, &restart), RejectReason::kDuplicate);  // same utime
  EXPECT_EQ(gate.admit(sampleAt(5000, 5, 5), 5000, &restart), RejectReason::kNone);
  EXPECT_EQ(gate.sequenceGaps(), 3);
  EXPECT_EQ(gate.admit(sampleAt(6000, 5, 4), 6000, &restart), RejectReason::kLate);
  EXPECT_EQ(gate.admit(sampleAt(4000, 5, 6), 6000, &restart), RejectReason::kLate);
}

TEST(InputGate, ExtremeSequencesAndReceiveTimesDoNotOverflow) {
  InputGate gate(50000, 5000, 20);
  bool restart = false;
  const std::int64_t top = INT64_MAX;
  EXPECT_EQ(gate.admit(sampleAt(1000, 5, top - 1), 1000, &restart), RejectReason::kNone);
  EXPECT_EQ(gate.admit(sampleAt(2000, 5, top), 2000, &restart), RejectReason::kNone);
  EXPECT_EQ(gate.sequenceGaps(), 0);
  InputGate jump(50000, 5000, 20);
  jump.admit(sampleAt(1000, 5, 1), 1000, &restart);
  EXPECT_EQ(jump.admit(sampleAt(2000, 5, top), 2000, &restart), RejectReason::kNone);
  EXPECT_EQ(jump.sequenceGaps(), top - 2);
  // Receive times at the ends of int64 (a damaged log): taken as no clock.
  InputGate wild(50000, 5000, 20);
  EXPECT_EQ(wild.admit(sampleAt(1000), INT64_MIN + 1, &restart), RejectReason::kNone);
  EXPECT_EQ(wild.admit(sampleAt(2000), INT64_MAX, &restart), RejectReason::kNone);
  EXPECT_EQ(wild.admit(sampleAt(3000), 0, &restart), RejectReason::kNone);
  EXPECT_EQ(wild.admit(sampleAt((std::int64_t{1} << 62) - 1), INT64_MIN, &restart), RejectReason::kTimeline);
}

// --- the attacks, through the pipeline ---------------------------------------------

struct AttackResult {
  int good = 0;
  int answered = 0;
  int flagged = 0;
  contactd::PipelineCounters counters;
};

/// The contact-free stream, sample by sample with its receive time, with
/// `inject(k)` messages (if any) after sample k.
template <typename Inject>
AttackResult runWithInjection(const contactd::DaemonConfig& cfg, bool v2, Inject inject) {
  const auto& s = freeScenario();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  AttackResult r;
  for (int k = 0; k < s.size(); ++k) {
    const std::int64_t recv = s.sample(k).utime;
    const auto m = v2 ? encodedV2(s, k, 1001, k + 1) : s.encoded(k);
    const std::int64_t accepted = p.counters().accepted;
    p.onJointState(m.data(), static_cast<int>(m.size()), recv);
    ++r.good;
    if (p.counters().accepted == accepted + 1 && p.lastUtime() == s.sample(k).utime) {
      ++r.answered;
      if (p.lastOutput().in_contact) ++r.flagged;
    }
    // The intruder's messages arrive after the good one (the stream is locked onto already).
    for (const auto& x : inject(k)) p.onJointState(x.data(), static_cast<int>(x.size()), recv + 200);
  }
  r.counters = p.counters();
  return r;
}

std::vector<std::uint8_t> withUtime(std::vector<std::uint8_t> m, std::int64_t utime) {
  contactd_test::putUtime(m, utime);
  return m;
}

TEST(PipelineAttacks, FutureSamplesEvery50msLeaveTheStreamAnswered) {
  const auto& cfg = defaultConfig();
  const auto& s = freeScenario();
  for (const std::int64_t ahead : {std::int64_t{1000000000000}, std::int64_t{20000}, (std::int64_t{1} << 62) - 1}) {
    const AttackResult r = runWithInjection(cfg, false, [&](int k) {
      std::vector<std::vector<std::uint8_t>> out;
      if (k % 50 == 25) {
        const std::int64_t t = ahead == (std::int64_t{1} << 62) - 1 ? ahead : s.sample(k).utime + ahead;
        out.push_back(withUtime(s.encoded(k), t));
      }
      return out;
    });
    EXPECT_EQ(r.answered, r.good) << "ahead " << ahead;
    EXPECT_EQ(r.flagged, 0) << "ahead " << ahead;
    EXPECT_EQ(r.counters.resets, 0) << "ahead " << ahead;
    EXPECT_EQ(r.counters.rejected[static_cast<std::size_t>(RejectReason::kTimeline)] +
                  r.counters.rejected[static_cast<std::size_t>(RejectReason::kTime)],
              s.size() / 50)
        << "ahead " << ahead;
  }
}

TEST(PipelineAttacks, SecondPublisherIsCountedNotMerged) {
  const auto& cfg = defaultConfig();
  const auto& s = freeScenario();
  // Another v2 publisher, the same clock + 0.5 ms, a different arm state.
  const AttackResult r = runWithInjection(cfg, true, [&](int k) {
    const contact::JointSample& x = s.sample(k);
    contact::VecN tau = x.tau;
    tau[1] += 5.0;
    return std::vector<std::vector<std::uint8_t>>{
        contactd_testing::encodeJointStateV2(x.utime + 500, x.q, x.qd, tau, 2002, k + 1)};
  });
  EXPECT_EQ(r.answered, r.good);
  EXPECT_EQ(r.flagged, 0);
  EXPECT_EQ(r.counters.rejected[static_cast<std::size_t>(RejectReason::kOtherSource)], s.size());
  EXPECT_EQ(r.counters.source_changes, 0);
}

TEST(PipelineAttacks, StatusShowsSourceSequenceGapsAndAuthentication) {
  auto cfg = defaultConfig();
  cfg.input.auth_key = bytes("sixteen bytes or more");
  const MessageAuthenticator auth(cfg.input.auth_key, cfg.channels.joint_state);
  const auto& s = freeScenario();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  std::int64_t seq = 0;
  for (int k = 0; k < 1000; ++k) {
    seq += (k % 100 == 99) ? 2 : 1;  // one message lost every 100
    const auto m = encodedV2(s, k, 77, seq, &auth);
    p.onJointState(m.data(), static_cast<int>(m.size()), s.sample(k).utime);
    const auto forged = encodedV2(s, k, 77, seq + 1);  // no MAC
    p.onJointState(forged.data(), static_cast<int>(forged.size()), s.sample(k).utime);
  }
  p.publishStatus("stopping");
  const auto& st = sink.status.back();
  EXPECT_EQ(st.accepted, 1000);
  EXPECT_EQ(st.source_id, 77);
  EXPECT_EQ(st.sequence_gaps, 10);  // k = 99, 199, ..., 999
  EXPECT_EQ(st.authenticated, 1);
  EXPECT_EQ(st.rejected[static_cast<std::size_t>(RejectReason::kAuth)], 1000);
  EXPECT_EQ(st.reject_reason[static_cast<std::size_t>(RejectReason::kAuth)], "auth");
  EXPECT_EQ(st.received, st.accepted + 1000);
}

TEST(PipelineAttacks, TwoRunsConcatenatedGiveStatusesThroughoutAndAGap) {
  const auto& cfg = defaultConfig();
  const auto& s = freeScenario();
  RecordingSink sink(cfg.channels);
  contactd::Pipeline p(cfg, sink);
  // The same 2 s run twice in a row (a second log appended): the clock goes back.
  for (int rep = 0; rep < 2; ++rep)
    for (int k = 0; k < s.size(); ++k) {
      const auto& m = s.encoded(k);
      p.onJointState(m.data(), static_cast<int>(m.size()), (rep * s.size() + k) * 1000);
    }
  // 5 Hz of sample time over 2 x 2 s, a restart between: about 20 statuses, one "gap".
  int gaps = 0;
  for (const auto& st : sink.status) gaps += st.state == "gap";
  EXPECT_EQ(gaps, 1);
  EXPECT_GE(sink.status.size(), 19u);
  EXPECT_LE(sink.status.size(), 22u);
  EXPECT_EQ(p.counters().timelines, 1);
  EXPECT_EQ(p.counters().accepted, 2 * s.size() - (cfg.input.timeline_confirm - 1));
}

}  // namespace
