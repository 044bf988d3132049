#pragma once
// Exact joint-state samples for the core's tests: the paper's trajectory
// (eq. 13) and a pure force fixed in the base frame at a point of one link,
//   tau_m = M(q) qdd + C(q, qd) qd + g(q) - J_c(q)^T f,
// from the core's own dynamics, so the residual sees exactly J_c^T f.

#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "contact/dynamics.hpp"
#include "contact/momentum_observer.hpp"

namespace contact {
namespace testing {

inline const std::string kLwrUrdf = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/lwr4plus.urdf";

struct SyntheticSpec {
  int link = 5;             ///< 0-based link
  Vec3 p_L = Vec3::Zero();  ///< contact point, link frame
  Vec3 f_B = Vec3::Zero();  ///< full force, base frame, N
  double onset = 0.5;       ///< s; linear ramp of `ramp` s from here
  double ramp = 0.2;
  double duration = 3.0;              ///< s
  double dt = 1e-3;                   ///< s, or per-sample periods from `period`
  std::function<double(int)> period;  ///< optional: period before sample k
  double torque_noise = 0.0;          ///< N m std
  double velocity_noise = 0.0;        ///< rad/s std
  unsigned seed = 3;
};

struct SyntheticRun {
  std::vector<JointSample> samples;
  std::vector<double> t;
  std::vector<VecN> tau_ext;  ///< J_c^T f, N m
  std::vector<double> scale;  ///< force profile 0..1
};

/// A 20 N-class push on link 6 near the paper's point, with the default
/// sensor noise, starting at `onset` s and running `duration` s.
inline SyntheticSpec noisyWristPush(double onset, double duration) {
  SyntheticSpec spec;
  spec.link = 5;
  spec.p_L = Vec3(-0.05, -0.05, -0.02);
  spec.f_B = Vec3(8.0, 12.0, -13.0);
  spec.onset = onset;
  spec.duration = duration;
  spec.torque_noise = 0.1;
  spec.velocity_noise = 1e-3;
  return spec;
}

inline SyntheticRun makeSynthetic(const RobotModel& model, const SyntheticSpec& spec) {
  const int n = model.n();
  DynamicsWorkspace ws(model);
  VecN q0 = VecN::Zero(n);
  if (n == 7) q0 << 0, 0, 0, M_PI / 2, 0, 0, M_PI / 4;
  std::mt19937 rng(spec.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  SyntheticRun run;
  double t = 0.0;
  for (int k = 0; t <= spec.duration; ++k) {
    const VecN q = q0 + VecN::Constant(n, 0.1 * (1 - std::cos(t)));
    const VecN qd = VecN::Constant(n, 0.1 * std::sin(t));
    const VecN qdd = VecN::Constant(n, 0.1 * std::cos(t));
    forwardKinematics(model, q, ws);
    velocities(model, qd, ws);
    MatN M;
    VecN g, Cqd;
    inertiaMatrix(model, ws, M);
    gravityTorque(model, ws, g);
    coriolisTorque(model, ws, Cqd);
    const double s = t < spec.onset ? 0.0 : std::min(1.0, (t - spec.onset) / spec.ramp);
    Mat3N J;
    pointJacobian(model, ws, spec.link, ws.T_B_L[spec.link] * spec.p_L, J);
    const VecN tau_ext = J.transpose() * (s * spec.f_B);
    JointSample js;
    js.utime = static_cast<std::int64_t>(std::llround(t * 1e6));
    js.q = q;
    js.qd = qd;
    js.tau = M * qdd + Cqd + g - tau_ext;
    for (int j = 0; j < n; ++j) {
      js.qd[j] += spec.velocity_noise * gauss(rng);
      js.tau[j] += spec.torque_noise * gauss(rng);
    }
    run.samples.push_back(js);
    run.t.push_back(t);
    run.tau_ext.push_back(tau_ext);
    run.scale.push_back(s);
    t += spec.period ? spec.period(k) : spec.dt;
  }
  return run;
}

}  // namespace testing
}  // namespace contact
