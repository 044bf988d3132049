#include "contact_testing/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "contact/sampler.hpp"

namespace contact::testing {

VecN paperStartPosture(int n) {
  VecN q0 = VecN::Zero(n);
  if (n == 7) {
    q0[3] = M_PI / 2;
    q0[6] = M_PI / 4;
  }
  return q0;
}

SyntheticSpec noisyWristPush(double onset, double duration) {
  SyntheticSpec spec;
  spec.force = ForceModel::kFixedInBase;
  spec.link = 5;
  spec.p_L = Vec3(-0.05, -0.05, -0.02);
  spec.f_B = Vec3(8.0, 12.0, -13.0);
  spec.onset = onset;
  spec.duration = duration;
  spec.torque_noise = 0.1;
  spec.velocity_noise = 1e-3;
  return spec;
}

namespace {

/// The force profile 0..1 at t: a ramp up from onset, down before end.
double profile(const SyntheticSpec& spec, double t) {
  if (t < spec.onset || t >= spec.end) return 0.0;
  if (spec.ramp <= 0.0) return 1.0;
  double s = std::min(1.0, (t - spec.onset) / spec.ramp);
  if (t > spec.end - spec.ramp) s = std::min(s, (spec.end - t) / spec.ramp);
  return s;
}

VecN trajectory(const VecN& q0, double a, double t, VecN* qd, VecN* qdd) {
  const int n = static_cast<int>(q0.size());
  *qd = VecN::Constant(n, a * std::sin(t));
  *qdd = VecN::Constant(n, a * std::cos(t));
  return q0.array() + a * (1.0 - std::cos(t));
}

}  // namespace

SyntheticRun makeSynthetic(const RobotModel& model, const SyntheticSpec& spec, const LinkSurfaces* surfaces) {
  const int n = model.n();
  const VecN q0 = spec.q0.size() == n ? spec.q0 : paperStartPosture(n);
  SyntheticRun run;
  run.point_L = spec.p_L;
  const bool tilted = spec.force == ForceModel::kTiltedNormal || spec.force == ForceModel::kTiltedNormalFixedInBase;
  if (spec.force != ForceModel::kNone && (spec.link < 0 || spec.link >= n))
    throw std::invalid_argument("makeSynthetic: link out of range");
  DynamicsWorkspace ws(model);
  Vec3 d_L = Vec3::UnitZ();  // unit force direction, link frame (tilted models)
  Vec3 d_B = Vec3::UnitZ();  // the same at the onset pose, base frame
  if (tilted) {
    SurfacePoint sp;
    if (surfaces == nullptr || (!surfaces->closestTouchablePoint(spec.link, spec.p_L, &sp) &&
                                !surfaces->closestPoint(spec.link, spec.p_L, &sp)))
      throw std::invalid_argument("makeSynthetic: the tilted models need the link's surface");
    run.point_L = sp.point;
    const Vec3 n_in = -sp.normal;
    const Vec3 t = spec.tilt_axis_L.cross(n_in);
    const double a = spec.tilt_deg * M_PI / 180.0;
    d_L = t.norm() > 1e-9 ? (std::cos(a) * n_in + std::sin(a) * t.normalized()).eval() : n_in;
    VecN qd, qdd;
    forwardKinematics(model, trajectory(q0, spec.amplitude, spec.onset, &qd, &qdd), ws);
    d_B = ws.T_B_L[spec.link].R * d_L;
  }
  MatN M(n, n);
  VecN g(n), Cqd(n), qd(n), qdd(n);
  Mat3N J(3, n);
  Sampler noise(spec.seed);
  const int count = spec.period ? -1 : static_cast<int>(std::floor(spec.duration / spec.dt + 1e-9)) + 1;
  double t = 0.0;
  for (int k = 0; spec.period ? t <= spec.duration : k < count; ++k) {
    if (!spec.period) t = k * spec.dt;
    JointSample s;
    s.utime = spec.start_utime + static_cast<std::int64_t>(std::llround(t * 1e6));
    s.q = trajectory(q0, spec.amplitude, t, &qd, &qdd);
    forwardKinematics(model, s.q, ws);
    inertiaMatrix(model, ws, M);
    gravityTorque(model, ws, g);
    velocities(model, qd, ws);
    coriolisTorque(model, ws, Cqd);
    const double scale = spec.force == ForceModel::kNone ? 0.0 : profile(spec, t);
    SyntheticTruth truth;
    VecN tau_ext = VecN::Zero(n);
    if (scale > 0.0) {
      const Pose& T = ws.T_B_L[spec.link];
      truth.active = true;
      truth.link = spec.link;
      truth.p_L = run.point_L;
      truth.p_B = T * run.point_L;
      switch (spec.force) {
        case ForceModel::kFixedInBase:
          truth.f_B = scale * spec.f_B;
          break;
        case ForceModel::kTiltedNormal:
          truth.f_B = T.R * (scale * spec.magnitude * d_L);
          break;
        default:
          truth.f_B = scale * spec.magnitude * d_B;
          break;
      }
      pointJacobian(model, ws, spec.link, truth.p_B, J);
      tau_ext = J.transpose() * truth.f_B;
    }
    s.qd = qd;
    s.tau = M * qdd + Cqd + g - tau_ext;
    for (int j = 0; j < n; ++j) {
      s.tau[j] += spec.torque_noise * noise.normal();
      s.qd[j] += spec.velocity_noise * noise.normal();
    }
    run.samples.push_back(s);
    run.t.push_back(t);
    run.tau_ext.push_back(tau_ext);
    run.scale.push_back(scale);
    run.truth.push_back(truth);
    if (spec.period) t += spec.period(k);
  }
  return run;
}

}  // namespace contact::testing
