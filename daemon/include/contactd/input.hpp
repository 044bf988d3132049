#pragma once
/// \file input.hpp
/// The input contract's checks, in two parts:
///  * parseJointState: a pure function from the bytes of one JOINT_STATE
///    message (joint_state_v2_t or joint_state_t) and the input spec to a
///    sample or a reason.  No state, no allocation, no system call; used by
///    the pipeline, the fuzzer and the test tools.
///  * InputGate: the stateful part, which decides whether a well-formed
///    sample belongs to the stream being estimated: one source (locked onto,
///    re-locked after it has been silent for max_gap), one timeline (a jump
///    is taken only after a run of consistent samples confirms it), in order.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "contact/momentum_observer.hpp"

namespace contactd {

/// Why a JOINT_STATE message was not used.  The order is the order of the
/// checks and of contactd_status_v2_t.reject_reason.
enum class RejectReason : int {
  kNone = -1,        ///< accepted
  kFingerprint = 0,  ///< neither joint_state_v2_t nor joint_state_t
  kSize,             ///< truncated, trailing bytes, or a mac_length other than 0 or 32
  kNumJoints,        ///< num_joints differs from the model's (negative and huge included)
  kAuth,             ///< a key is configured and the MAC is missing or wrong (joint_state_t has none)
  kUnsourced,        ///< joint_state_t while input.require_source, or source_id 0 / sequence <= 0
  kNonFinite,        ///< a NaN or infinite position, velocity or torque
  kJointLimit,       ///< a position beyond the URDF limits by more than input.limit_margin
  kVelocity,         ///< |qdot| > input.max_velocity
  kTorque,           ///< |tau| > input.max_torque
  kTime,             ///< utime negative or >= 2^62 us
  kOtherSource,      ///< another source than the one locked onto, while that one is alive
  kDuplicate,        ///< the same sequence number (or, for joint_state_t, utime) again
  kLate,             ///< behind the last accepted sample (utime or sequence going back)
  kTimeline,         ///< more than input.max_gap ahead, or a new source: waiting for confirmation
  kCount
};
constexpr int kNumRejectReasons = static_cast<int>(RejectReason::kCount);

/// Name of a reason as published in contactd_status_v2_t.reject_reason.
const char* rejectReasonName(RejectReason reason);

/// HMAC-SHA256 (RFC 2104) for one fixed key and one fixed message prefix
/// (the channel name and a 0 byte), with the keyed inner and outer SHA-256
/// states computed once: a tag costs two SHA-256 passes and allocates
/// nothing.  SHA-256 is libcrypto's; tests cross-check the tags against
/// OpenSSL's HMAC() and Python's hmac.
class MessageAuthenticator {
 public:
  static constexpr int kTagBytes = 32;
  MessageAuthenticator();
  MessageAuthenticator(const std::vector<std::uint8_t>& key, const std::string& channel);
  bool enabled() const { return enabled_; }
  /// tag = HMAC-SHA256(key, channel || 0x00 || data[0..size)).
  void tag(const std::uint8_t* data, std::size_t size, std::uint8_t out[kTagBytes]) const;
  /// Constant-time comparison of tag(data) with `mac`.
  bool verify(const std::uint8_t* data, std::size_t size, const std::uint8_t* mac) const;

 private:
  bool enabled_ = false;
  // libcrypto's SHA256_CTX, kept opaque here (its size is checked in the .cpp).
  alignas(8) std::array<std::uint8_t, 112> inner_{};
  alignas(8) std::array<std::uint8_t, 112> outer_{};
};

/// What parseJointState needs, fixed at start-up.
struct InputSpec {
  int num_joints = 0;
  contact::VecN sign;           ///< q_urdf = sign q_msg + offset (qdot, tau take the sign)
  contact::VecN offset;         ///< rad
  contact::VecN torque_offset;  ///< N m, subtracted after the sign (torque sensor offsets)
  contact::VecN lower, upper;   ///< URDF limits, rad
  double limit_margin = 0.2;    ///< rad
  double max_velocity = 10.0;   ///< rad/s
  double max_torque = 1000.0;   ///< N m
  bool require_source = false;  ///< refuse joint_state_t (no source identity)
  MessageAuthenticator auth;    ///< enabled: every message must carry a valid MAC
};

/// One parsed, checked message.  Size the vectors once (resize) and reuse:
/// parsing writes into them and allocates nothing.
struct ParsedSample {
  contact::JointSample sample;  ///< utime, q, qd, tau in the URDF's convention
  bool sourced = false;         ///< joint_state_v2_t
  std::int64_t source_id = 0;   ///< 0 for joint_state_t
  std::int64_t sequence = 0;    ///< 0 for joint_state_t
  bool authenticated = false;   ///< carried a MAC that verified
  void resize(int n);
};

/// Check one message; RejectReason::kNone and *out filled when it is well
/// formed and within the limits.  Never throws, any bytes, any size.
RejectReason parseJointState(const void* data, int size, const InputSpec& spec, ParsedSample* out);

/// Encoded size of a joint_state_v2_t with n joints and a MAC of mac_length bytes.
constexpr int jointStateV2Size(int n, int mac_length) { return 8 + 8 + 8 + 8 + 4 + 24 * n + 4 + mac_length; }
/// Encoded size of a joint_state_t with n joints.
constexpr int jointStateV1Size(int n) { return 8 + 8 + 4 + 24 * n; }

/// The stateful admission of parsed samples: source lock and timeline.
class InputGate {
 public:
  /// recv_utime when no receive clock is known: then a jump always waits for confirmation.
  static constexpr std::int64_t kUnknownReceiveTime = INT64_MIN;

  /// max_gap_us: a source silent (receive time) this long may be replaced;
  /// without a receive clock, a sample this far ahead opens a candidate
  /// timeline.  max_lead_us: with one, a sample whose clock runs this much
  /// further ahead of the receive clock than the stream's did opens one.
  /// confirm: the consecutive consistent samples that confirm a candidate.
  InputGate(std::int64_t max_gap_us, std::int64_t max_lead_us, int confirm);

  /// Admit a parsed sample received at recv_utime (us, any monotonic clock,
  /// or kUnknownReceiveTime).  kNone: accepted; *restart is then true when
  /// the estimator must restart (a new timeline or source was taken).
  RejectReason admit(const ParsedSample& s, std::int64_t recv_utime, bool* restart);

  bool locked() const { return have_; }
  std::int64_t sourceId() const { return source_; }
  std::int64_t lastUtime() const { return last_utime_; }
  std::int64_t timelines() const { return timelines_; }           ///< candidate timelines taken
  std::int64_t sourceChanges() const { return source_changes_; }  ///< re-locks onto another source
  std::int64_t sequenceGaps() const { return sequence_gaps_; }    ///< messages missing in the sequence

 private:
  RejectReason candidate(const ParsedSample& s, std::int64_t recv, RejectReason pending, bool* restart);
  void take(const ParsedSample& s, std::int64_t recv);

  std::int64_t max_gap_us_;
  std::int64_t max_lead_us_;
  int confirm_;
  std::int64_t lead_ref_ = 0;  ///< reference lead of the sample clock over the receive clock, us
  bool have_ = false;
  std::int64_t source_ = 0;
  std::int64_t last_utime_ = 0;
  std::int64_t last_sequence_ = 0;
  std::int64_t last_recv_ = kUnknownReceiveTime;
  // The candidate timeline: a run of consistent samples off the current one.
  int cand_count_ = 0;
  std::int64_t cand_source_ = 0;
  std::int64_t cand_utime_ = 0;
  std::int64_t cand_sequence_ = 0;
  std::int64_t timelines_ = 0;
  std::int64_t source_changes_ = 0;
  std::int64_t sequence_gaps_ = 0;
};

}  // namespace contactd
