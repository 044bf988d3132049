#include "contactd_testing/synthetic_scenario.hpp"

#include <cmath>
#include <stdexcept>

#include "contact_estimation/joint_state_t.hpp"
#include "contact_estimation/joint_state_v2_t.hpp"

namespace contactd_testing {

std::vector<std::uint8_t> encodeJointState(std::int64_t utime, const contact::VecN& q, const contact::VecN& qd,
                                           const contact::VecN& tau) {
  contact_estimation::joint_state_t m;
  m.utime = utime;
  m.num_joints = static_cast<std::int32_t>(q.size());
  m.position.assign(q.data(), q.data() + q.size());
  m.velocity.assign(qd.data(), qd.data() + qd.size());
  m.torque.assign(tau.data(), tau.data() + tau.size());
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  return buf;
}

std::vector<std::uint8_t> encodeJointStateV2(std::int64_t utime, const contact::VecN& q, const contact::VecN& qd,
                                             const contact::VecN& tau, std::int64_t source_id, std::int64_t sequence,
                                             const contactd::MessageAuthenticator* auth) {
  contact_estimation::joint_state_v2_t m;
  m.utime = utime;
  m.source_id = source_id;
  m.sequence = sequence;
  m.num_joints = static_cast<std::int32_t>(q.size());
  m.position.assign(q.data(), q.data() + q.size());
  m.velocity.assign(qd.data(), qd.data() + qd.size());
  m.torque.assign(tau.data(), tau.data() + tau.size());
  const bool sign = auth != nullptr && auth->enabled();
  m.mac_length = sign ? contactd::MessageAuthenticator::kTagBytes : 0;
  m.mac.assign(static_cast<std::size_t>(m.mac_length), 0);
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  if (sign) {
    // The MAC covers the bytes before mac_length; it sits at the very end.
    const std::size_t covered = buf.size() - 4 - contactd::MessageAuthenticator::kTagBytes;
    auth->tag(buf.data(), covered, buf.data() + covered + 4);
  }
  return buf;
}

SyntheticScenario::SyntheticScenario(const contact::RobotModel& model, const contact::LinkSurfaces& surfaces,
                                     const SyntheticConfig& cfg) {
  contact::testing::SyntheticSpec spec;
  spec.duration = cfg.duration;
  spec.dt = cfg.sample_period;
  spec.start_utime = cfg.start_utime;
  spec.q0 = cfg.q0;
  spec.amplitude = cfg.amplitude;
  spec.force = cfg.magnitude > 0.0 ? contact::testing::ForceModel::kTiltedNormal : contact::testing::ForceModel::kNone;
  spec.link = cfg.link;
  spec.p_L = cfg.point_L;
  spec.magnitude = cfg.magnitude;
  spec.tilt_deg = cfg.tilt_deg;
  spec.tilt_axis_L = cfg.tilt_axis_L;
  spec.onset = cfg.onset;
  spec.ramp = cfg.ramp;
  spec.end = cfg.end;
  spec.torque_noise = cfg.torque_noise;
  spec.velocity_noise = cfg.velocity_noise;
  spec.seed = cfg.seed;
  contact::testing::SyntheticRun run = contact::testing::makeSynthetic(model, spec, &surfaces);
  samples_ = std::move(run.samples);
  truth_ = std::move(run.truth);
  p_L_ = run.point_L;
  encoded_.reserve(samples_.size());
  for (const contact::JointSample& s : samples_) encoded_.push_back(encodeJointState(s.utime, s.q, s.qd, s.tau));
}

}  // namespace contactd_testing
