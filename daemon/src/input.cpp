#include "contactd/input.hpp"

// SHA256_Init/Update/Final are deprecated in OpenSSL 3 in favour of EVP,
// whose contexts allocate per message; the low-level functions work on a
// caller-owned state and allocate nothing, which the live path needs.
#define OPENSSL_SUPPRESS_DEPRECATED
#include <openssl/crypto.h>
#include <openssl/sha.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>

#include "contact_estimation/joint_state_t.hpp"
#include "contact_estimation/joint_state_v2_t.hpp"

namespace contactd {
namespace {

static_assert(sizeof(SHA256_CTX) == 112, "MessageAuthenticator's state buffers assume a 112-byte SHA256_CTX");

constexpr const char* kReasonNames[kNumRejectReasons] = {
    "fingerprint", "size",   "num_joints", "auth",         "unsourced", "non_finite", "joint_limit",
    "velocity",    "torque", "time",       "other_source", "duplicate", "late",       "timeline"};

// Times at or beyond 2^62 us (146,000 years) are nonsense; rejecting them
// keeps every time sum and difference downstream far from int64 overflow.
constexpr std::int64_t kMaxUtime = std::int64_t{1} << 62;

std::uint64_t readBigEndian64(const std::uint8_t* b) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | b[i];
  return v;
}

std::int32_t readBigEndian32(const std::uint8_t* b) {
  const std::uint32_t v =
      (std::uint32_t{b[0]} << 24) | (std::uint32_t{b[1]} << 16) | (std::uint32_t{b[2]} << 8) | std::uint32_t{b[3]};
  return static_cast<std::int32_t>(v);
}

double readDouble(const std::uint8_t* b) {
  const std::uint64_t v = readBigEndian64(b);
  double d;
  std::memcpy(&d, &v, sizeof d);
  return d;
}

// The generated types' fingerprints (getHash() computes them once).
std::int64_t fingerprintV1() { return contact_estimation::joint_state_t::getHash(); }
std::int64_t fingerprintV2() { return contact_estimation::joint_state_v2_t::getHash(); }
}  // namespace

const char* rejectReasonName(RejectReason reason) {
  const int i = static_cast<int>(reason);
  return (i >= 0 && i < kNumRejectReasons) ? kReasonNames[i] : "none";
}

// --- MessageAuthenticator -----------------------------------------------------

MessageAuthenticator::MessageAuthenticator() = default;

MessageAuthenticator::MessageAuthenticator(const std::vector<std::uint8_t>& key, const std::string& channel)
    : enabled_(true) {
  constexpr std::size_t kBlock = 64;
  std::uint8_t k0[kBlock] = {};
  if (key.size() > kBlock) {
    SHA256(key.data(), key.size(), k0);
  } else if (!key.empty()) {
    std::memcpy(k0, key.data(), key.size());
  }
  std::uint8_t pad[kBlock];
  auto* inner = reinterpret_cast<SHA256_CTX*>(inner_.data());
  auto* outer = reinterpret_cast<SHA256_CTX*>(outer_.data());
  for (std::size_t i = 0; i < kBlock; ++i) pad[i] = static_cast<std::uint8_t>(k0[i] ^ 0x36);
  SHA256_Init(inner);
  SHA256_Update(inner, pad, kBlock);
  // The fixed prefix of every message: the channel and a 0 byte.
  SHA256_Update(inner, channel.data(), channel.size());
  const std::uint8_t zero = 0;
  SHA256_Update(inner, &zero, 1);
  for (std::size_t i = 0; i < kBlock; ++i) pad[i] = static_cast<std::uint8_t>(k0[i] ^ 0x5c);
  SHA256_Init(outer);
  SHA256_Update(outer, pad, kBlock);
  OPENSSL_cleanse(k0, sizeof k0);
  OPENSSL_cleanse(pad, sizeof pad);
}

void MessageAuthenticator::tag(const std::uint8_t* data, std::size_t size, std::uint8_t out[kTagBytes]) const {
  SHA256_CTX ctx;
  std::memcpy(&ctx, inner_.data(), sizeof ctx);
  SHA256_Update(&ctx, data, size);
  std::uint8_t inner_hash[kTagBytes];
  SHA256_Final(inner_hash, &ctx);
  std::memcpy(&ctx, outer_.data(), sizeof ctx);
  SHA256_Update(&ctx, inner_hash, sizeof inner_hash);
  SHA256_Final(out, &ctx);
}

bool MessageAuthenticator::verify(const std::uint8_t* data, std::size_t size, const std::uint8_t* mac) const {
  std::uint8_t expected[kTagBytes];
  tag(data, size, expected);
  return CRYPTO_memcmp(expected, mac, kTagBytes) == 0;
}

// --- parseJointState --------------------------------------------------------

void ParsedSample::resize(int n) {
  sample.q.setZero(n);
  sample.qd.setZero(n);
  sample.tau.setZero(n);
}

RejectReason parseJointState(const void* data, int size, const InputSpec& spec, ParsedSample* out) {
  const auto* b = static_cast<const std::uint8_t*>(data);
  if (b == nullptr || size < 8) return RejectReason::kSize;
  const auto fingerprint = static_cast<std::int64_t>(readBigEndian64(b));
  const bool v2 = fingerprint == fingerprintV2();
  if (!v2 && fingerprint != fingerprintV1()) return RejectReason::kFingerprint;
  const int n = spec.num_joints;
  // Layout after the fingerprint: utime, [source_id, sequence,] num_joints,
  // then three double arrays, [then mac_length and the MAC].
  const int header = v2 ? 36 : 20;
  if (size < header) return RejectReason::kSize;
  if (readBigEndian32(b + header - 4) != n) return RejectReason::kNumJoints;
  const int arrays_end = header + 24 * n;
  int mac_length = 0;
  if (v2) {
    if (size < arrays_end + 4) return RejectReason::kSize;
    mac_length = readBigEndian32(b + arrays_end);
    if (mac_length != 0 && mac_length != MessageAuthenticator::kTagBytes) return RejectReason::kSize;
    if (size != arrays_end + 4 + mac_length) return RejectReason::kSize;
  } else if (size != arrays_end) {
    return RejectReason::kSize;
  }
  out->authenticated = false;
  if (spec.auth.enabled()) {
    if (mac_length == 0) return RejectReason::kAuth;
    if (!spec.auth.verify(b, static_cast<std::size_t>(arrays_end), b + arrays_end + 4)) return RejectReason::kAuth;
    out->authenticated = true;
  }
  out->sourced = v2;
  if (v2) {
    out->source_id = static_cast<std::int64_t>(readBigEndian64(b + 16));
    out->sequence = static_cast<std::int64_t>(readBigEndian64(b + 24));
    if (out->source_id == 0 || out->sequence <= 0) return RejectReason::kUnsourced;
  } else {
    if (spec.require_source) return RejectReason::kUnsourced;
    out->source_id = 0;
    out->sequence = 0;
  }

  const std::uint8_t* pos = b + header;
  const std::uint8_t* vel = pos + 8 * n;
  const std::uint8_t* tau = vel + 8 * n;
  contact::JointSample& s = out->sample;
  for (int i = 0; i < n; ++i) {
    s.q[i] = readDouble(pos + 8 * i);
    s.qd[i] = readDouble(vel + 8 * i);
    s.tau[i] = readDouble(tau + 8 * i);
    if (!std::isfinite(s.q[i]) || !std::isfinite(s.qd[i]) || !std::isfinite(s.tau[i])) return RejectReason::kNonFinite;
  }
  for (int i = 0; i < n; ++i) {
    s.q[i] = spec.sign[i] * s.q[i] + spec.offset[i];
    if (s.q[i] < spec.lower[i] - spec.limit_margin || s.q[i] > spec.upper[i] + spec.limit_margin)
      return RejectReason::kJointLimit;
  }
  for (int i = 0; i < n; ++i) {
    if (std::abs(s.qd[i]) > spec.max_velocity) return RejectReason::kVelocity;
    s.qd[i] *= spec.sign[i];
  }
  for (int i = 0; i < n; ++i) {
    if (std::abs(s.tau[i]) > spec.max_torque) return RejectReason::kTorque;
    s.tau[i] = spec.sign[i] * s.tau[i] - spec.torque_offset[i];
  }
  // Negative or absurdly large times are rejected: with every time in
  // [0, 2^62) the estimator's sums and differences cannot overflow.
  const auto utime = static_cast<std::int64_t>(readBigEndian64(b + 8));
  if (utime < 0 || utime >= kMaxUtime) return RejectReason::kTime;
  s.utime = utime;
  return RejectReason::kNone;
}

// --- InputGate --------------------------------------------------------------

InputGate::InputGate(std::int64_t max_gap_us, std::int64_t max_lead_us, int confirm)
    : max_gap_us_(max_gap_us), max_lead_us_(max_lead_us), confirm_(confirm < 1 ? 1 : confirm) {}

void InputGate::take(const ParsedSample& s, std::int64_t recv) {
  // The lead of the sample clock over the receive clock: its largest value
  // (least transport delay) so far, let down by 1000 ppm of receive time so
  // that it follows a source clock slower than ours.
  if (recv != kUnknownReceiveTime) {
    const std::int64_t lead = s.sample.utime - recv;
    const bool fresh = !have_ || last_recv_ == kUnknownReceiveTime || s.source_id != source_ || cand_count_ > 0;
    lead_ref_ = fresh ? lead : std::max(lead, lead_ref_ - (recv - last_recv_) / 1000);
  }
  have_ = true;
  source_ = s.source_id;
  last_utime_ = s.sample.utime;
  last_sequence_ = s.sequence;
  last_recv_ = recv;
  cand_count_ = 0;
}

RejectReason InputGate::admit(const ParsedSample& s, std::int64_t recv, bool* restart) {
  *restart = false;
  // A receive time beyond +-2^61 us (73,000 years) is no clock (a damaged
  // log's timestamps): bounded, every difference below stays far from overflow.
  constexpr std::int64_t kMaxReceiveTime = std::int64_t{1} << 61;
  if (recv > kMaxReceiveTime || recv < -kMaxReceiveTime) recv = kUnknownReceiveTime;
  const std::int64_t utime = s.sample.utime;
  if (!have_) {
    take(s, recv);
    return RejectReason::kNone;
  }
  const bool clock = recv != kUnknownReceiveTime && last_recv_ != kUnknownReceiveTime;
  if (s.source_id != source_) {
    // Another source may take over only once the locked one is silent.
    const bool silent = clock && recv - last_recv_ > max_gap_us_;
    if (!silent) return RejectReason::kOtherSource;
    return candidate(s, recv, RejectReason::kTimeline, restart);
  }
  if (s.sourced) {
    if (s.sequence == last_sequence_) return RejectReason::kDuplicate;
    if (s.sequence < last_sequence_) return candidate(s, recv, RejectReason::kLate, restart);
  }
  if (utime == last_utime_) return RejectReason::kDuplicate;
  if (utime < last_utime_) return candidate(s, recv, RejectReason::kLate, restart);
  // Ahead: with a receive clock, the sample clock may not run ahead of it
  // by more than max_lead (a pause shows on both clocks; a sample stamped
  // in the future only on one).  Without one, by at most max_gap.
  const bool ahead = clock ? (utime - recv) > lead_ref_ + max_lead_us_ : utime - last_utime_ > max_gap_us_;
  if (ahead) return candidate(s, recv, RejectReason::kTimeline, restart);
  // Both sequences are >= 1 and this one is larger: the difference cannot overflow.
  if (s.sourced && s.sequence - last_sequence_ > 1) {
    const std::int64_t missing = s.sequence - last_sequence_ - 1;
    sequence_gaps_ = missing > INT64_MAX - sequence_gaps_ ? INT64_MAX : sequence_gaps_ + missing;
  }
  take(s, recv);
  return RejectReason::kNone;
}

RejectReason InputGate::candidate(const ParsedSample& s, std::int64_t recv, RejectReason pending, bool* restart) {
  const std::int64_t utime = s.sample.utime;
  const bool continues = cand_count_ > 0 && s.source_id == cand_source_ && utime > cand_utime_ &&
                         utime - cand_utime_ <= max_gap_us_ && (!s.sourced || s.sequence > cand_sequence_);
  cand_count_ = continues ? cand_count_ + 1 : 1;
  cand_source_ = s.source_id;
  cand_utime_ = utime;
  cand_sequence_ = s.sequence;
  if (cand_count_ < confirm_) return pending;
  if (s.source_id != source_) {
    ++source_changes_;
  } else {
    ++timelines_;
  }
  take(s, recv);
  *restart = true;
  return RejectReason::kNone;
}

}  // namespace contactd
