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
  const int n = model.n();
  contact::VecN q0 = cfg.q0;
  if (q0.size() != n) {
    q0.setZero(n);
    if (n == 7) {
      q0[3] = M_PI / 2;
      q0[6] = M_PI / 4;
    }
  }
  const bool force = cfg.magnitude > 0.0;
  contact::Vec3 d_L = contact::Vec3::UnitZ();  // unit force direction, link frame
  if (force) {
    if (cfg.link < 0 || cfg.link >= n) throw std::invalid_argument("SyntheticScenario: link out of range");
    contact::SurfacePoint sp;
    if (!surfaces.closestTouchablePoint(cfg.link, cfg.point_L, &sp) &&
        !surfaces.closestPoint(cfg.link, cfg.point_L, &sp))
      throw std::invalid_argument("SyntheticScenario: the link has no surface");
    p_L_ = sp.point;
    const contact::Vec3 n_in = -sp.normal;
    contact::Vec3 t = cfg.tilt_axis_L.cross(n_in);
    const double a = cfg.tilt_deg * M_PI / 180.0;
    d_L = t.norm() > 1e-9 ? (std::cos(a) * n_in + std::sin(a) * t.normalized()).eval() : n_in;
  }
  contact::DynamicsWorkspace ws(model);
  contact::MatN M(n, n);
  contact::VecN g(n), Cqd(n), qdd(n), tau(n);
  contact::Mat3N J(3, n);
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int count = static_cast<int>(std::floor(cfg.duration / cfg.sample_period + 1e-9)) + 1;
  samples_.resize(static_cast<std::size_t>(count));
  truth_.resize(static_cast<std::size_t>(count));
  encoded_.resize(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    const double t = k * cfg.sample_period;
    contact::JointSample& s = samples_[static_cast<std::size_t>(k)];
    s.utime = cfg.start_utime + static_cast<std::int64_t>(std::llround(t * 1e6));
    s.q = q0.array() + cfg.amplitude * (1.0 - std::cos(t));
    s.qd = contact::VecN::Constant(n, cfg.amplitude * std::sin(t));
    qdd = contact::VecN::Constant(n, cfg.amplitude * std::cos(t));
    contact::forwardKinematics(model, s.q, ws);
    contact::inertiaMatrix(model, ws, M);
    contact::gravityTorque(model, ws, g);
    contact::velocities(model, s.qd, ws);
    contact::coriolisTorque(model, ws, Cqd);
    tau = M * qdd + Cqd + g;

    double mag = 0.0;
    if (force) {
      if (t >= cfg.onset && t < cfg.end) {
        mag = cfg.ramp > 0 ? cfg.magnitude * std::min(1.0, (t - cfg.onset) / cfg.ramp) : cfg.magnitude;
        if (t > cfg.end - cfg.ramp && cfg.ramp > 0) mag = std::min(mag, cfg.magnitude * (cfg.end - t) / cfg.ramp);
      }
    }
    SyntheticTruth& tr = truth_[static_cast<std::size_t>(k)];
    if (mag > 0.0) {
      const contact::Pose& T = ws.T_B_L[cfg.link];
      tr.active = true;
      tr.link = cfg.link;
      tr.p_L = p_L_;
      tr.p_B = T * p_L_;
      tr.f_B = T.R * (mag * d_L);
      contact::pointJacobian(model, ws, cfg.link, tr.p_B, J);
      tau -= J.transpose() * tr.f_B;
    }
    s.tau = tau;
    contact::VecN qd_meas = s.qd;
    for (int i = 0; i < n; ++i) {
      s.tau[i] += cfg.torque_noise * normal(rng);
      qd_meas[i] += cfg.velocity_noise * normal(rng);
    }
    s.qd = qd_meas;
    encoded_[static_cast<std::size_t>(k)] = encodeJointState(s.utime, s.q, s.qd, s.tau);
  }
}

}  // namespace contactd_testing
