#include "contact/dynamics.hpp"

#include <cmath>

namespace contact {
namespace {

// Spatial algebra, (angular; linear) about the base origin.
inline Vec3 ang(const Vec6& x) { return x.head<3>(); }
inline Vec3 lin(const Vec6& x) { return x.tail<3>(); }
inline Vec6 cat(const Vec3& a, const Vec3& b) {
  Vec6 x;
  x << a, b;
  return x;
}
/// Motion cross product u x m.
inline Vec6 crossMotion(const Vec6& u, const Vec6& m) {
  return cat(ang(u).cross(ang(m)), ang(u).cross(lin(m)) + lin(u).cross(ang(m)));
}
/// Force cross product u x* f.
inline Vec6 crossForce(const Vec6& u, const Vec6& f) {
  return cat(ang(u).cross(ang(f)) + lin(u).cross(lin(f)), ang(u).cross(lin(f)));
}
/// Spatial inertia (mass m, first moment h = m c, rotational inertia K about
/// the origin) times a motion vector.
inline Vec6 inertiaTimes(double m, const Vec3& h, const Mat3& K, const Vec6& x) {
  return cat(K * ang(x) + h.cross(lin(x)), m * lin(x) - h.cross(ang(x)));
}
inline Mat3 rotationAbout(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}
/// Rotational inertia about the base origin of link i.
inline Mat3 inertiaAboutOrigin(const RobotModel& model, const DynamicsWorkspace& ws, int i) {
  const Mat3 Sc = skew(ws.com_B[i]);
  return ws.I_B[i] - model.bodies[i].mass * Sc * Sc;
}

}  // namespace

DynamicsWorkspace::DynamicsWorkspace(const RobotModel& model) : n(model.n()) {
  for (int i = 0; i < kMaxJoints; ++i) {
    z_B[i].setZero();
    com_B[i].setZero();
    I_B[i].setZero();
    S[i].setZero();
    v[i].setZero();
    F[i].setZero();
    m_c[i] = 0.0;
    h_c[i].setZero();
    K_c[i].setZero();
  }
}

void forwardKinematics(const RobotModel& model, const VecN& q, DynamicsWorkspace& ws) {
  Pose parent;  // root link = base frame
  for (int i = 0; i < ws.n; ++i) {
    const Body& b = model.bodies[i];
    Pose T = parent * b.T_parent_joint;
    ws.z_B[i] = T.R * b.axis;
    T.R = T.R * rotationAbout(b.axis, q[i]);
    ws.T_B_L[i] = T;
    ws.com_B[i] = T * b.com;
    ws.I_B[i] = T.R * b.inertia * T.R.transpose();
    ws.S[i] = cat(ws.z_B[i], T.p.cross(ws.z_B[i]));
    parent = T;
  }
}

void linkJacobian(const RobotModel& model, const DynamicsWorkspace& ws, int link, Mat6N& J) {
  (void)model;
  J.setZero(6, ws.n);
  const Vec3& p = ws.T_B_L[link].p;
  for (int j = 0; j <= link; ++j) {
    J.block<3, 1>(0, j) = ws.z_B[j].cross(p - ws.T_B_L[j].p);
    J.block<3, 1>(3, j) = ws.z_B[j];
  }
}

void pointJacobian(const RobotModel& model, const DynamicsWorkspace& ws, int link, const Vec3& p_B, Mat3N& J) {
  (void)model;
  J.setZero(3, ws.n);
  for (int j = 0; j <= link; ++j) J.col(j) = ws.z_B[j].cross(p_B - ws.T_B_L[j].p);
}

void inertiaMatrix(const RobotModel& model, DynamicsWorkspace& ws, MatN& M) {
  const int n = ws.n;
  M.resize(n, n);
  double m = 0.0;
  Vec3 h = Vec3::Zero();
  Mat3 K = Mat3::Zero();
  for (int j = n - 1; j >= 0; --j) {
    const double mj = model.bodies[j].mass;
    m += mj;
    h += mj * ws.com_B[j];
    K += inertiaAboutOrigin(model, ws, j);
    const Vec6 Fj = inertiaTimes(m, h, K, ws.S[j]);  // composite inertia of subtree j times S_j
    for (int i = 0; i <= j; ++i) {
      const double Mij = ws.S[i].dot(Fj);
      M(i, j) = Mij;
      M(j, i) = Mij;
    }
  }
}

void gravityTorque(const RobotModel& model, DynamicsWorkspace& ws, VecN& g) {
  const int n = ws.n;
  g.resize(n);
  double m = 0.0;
  Vec3 h = Vec3::Zero();
  const Vec3& a_g = model.gravity_B;
  for (int j = n - 1; j >= 0; --j) {
    m += model.bodies[j].mass;
    h += model.bodies[j].mass * ws.com_B[j];
    // Holding torque against the subtree's weight: -z_j . ((h - m p_j) x a_g).
    g[j] = -ws.z_B[j].dot((h - m * ws.T_B_L[j].p).cross(a_g));
  }
}

void velocities(const RobotModel& model, const VecN& qdot, DynamicsWorkspace& ws) {
  (void)model;
  Vec6 v = Vec6::Zero();
  for (int i = 0; i < ws.n; ++i) {
    v += ws.S[i] * qdot[i];
    ws.v[i] = v;
  }
}

void coriolisTorque(const RobotModel& model, DynamicsWorkspace& ws, VecN& Cqd) {
  // Recursive Newton-Euler with zero acceleration and no gravity.
  const int n = ws.n;
  Cqd.resize(n);
  Vec6 a = Vec6::Zero();
  Vec6 vprev = Vec6::Zero();
  for (int i = 0; i < n; ++i) {
    const Vec6 Sqd = ws.v[i] - vprev;  // S_i qdot_i
    a += crossMotion(ws.v[i], Sqd);
    const double mi = model.bodies[i].mass;
    const Vec3 hi = mi * ws.com_B[i];
    const Mat3 Ki = inertiaAboutOrigin(model, ws, i);
    ws.F[i] = inertiaTimes(mi, hi, Ki, a) + crossForce(ws.v[i], inertiaTimes(mi, hi, Ki, ws.v[i]));
    vprev = ws.v[i];
  }
  Vec6 F = Vec6::Zero();
  for (int i = n - 1; i >= 0; --i) {
    F += ws.F[i];
    Cqd[i] = ws.S[i].dot(F);
  }
}

void coriolisTransposeTorque(const RobotModel& model, DynamicsWorkspace& ws, VecN& CTqd) {
  const int n = ws.n;
  CTqd.resize(n);
  Vec6 H = Vec6::Zero();  // momentum of the subtree, spatial about the origin
  for (int j = n - 1; j >= 0; --j) {
    const double mj = model.bodies[j].mass;
    H += inertiaTimes(mj, mj * ws.com_B[j], inertiaAboutOrigin(model, ws, j), ws.v[j]);
    CTqd[j] = crossMotion(ws.v[j], ws.S[j]).dot(H);
  }
}

void coriolisMatrix(const RobotModel& model, DynamicsWorkspace& ws, MatN& C) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  const int n = ws.n;
  C.setZero(n, n);
  for (int b = 0; b < n; ++b) {
    const double m = model.bodies[b].mass;
    const Vec3 h = m * ws.com_B[b];
    const Mat3 K = inertiaAboutOrigin(model, ws, b);
    Mat6 I;
    I << K, skew(h), -skew(h), m * Mat3::Identity();
    const Vec6& v = ws.v[b];
    Mat6 vxf;  // v x* (force cross)
    vxf << skew(ang(v)), skew(lin(v)), Mat3::Zero(), skew(ang(v));
    Mat6 vxm;  // v x (motion cross)
    vxm << skew(ang(v)), Mat3::Zero(), skew(lin(v)), skew(ang(v));
    const Vec6 hv = I * v;
    Mat6 hbar;  // (f)x-bar: hbar u = u x* f
    hbar << -skew(ang(hv)), -skew(lin(hv)), -skew(lin(hv)), Mat3::Zero();
    const Mat6 B = 0.5 * (vxf * I + hbar - I * vxm);
    for (int j = 0; j <= b; ++j) {
      const Vec6 col = I * crossMotion(ws.v[j], ws.S[j]) + B * ws.S[j];  // (I Jdot + B J) column j
      for (int i = 0; i <= b; ++i) C(i, j) += ws.S[i].dot(col);
    }
  }
}

void frictionTorque(const FrictionConfig& cfg, const VecN& qdot, VecN& tau_fric) {
  const int n = static_cast<int>(qdot.size());
  tau_fric.setZero(n);
  if (cfg.viscous.size() == n) tau_fric += cfg.viscous.cwiseProduct(qdot);
  if (cfg.coulomb.size() == n)
    for (int i = 0; i < n; ++i) tau_fric[i] += cfg.coulomb[i] * std::tanh(qdot[i] / cfg.smoothing_velocity);
}

void residualTerms(const RobotModel& model, const FrictionConfig& friction, const VecN& q, const VecN& qdot,
                   DynamicsWorkspace& ws, MatN& M, VecN& beta) {
  forwardKinematics(model, q, ws);
  velocities(model, qdot, ws);
  const int n = ws.n;
  M.resize(n, n);
  beta.resize(n);
  // One backward pass: composite inertia (for M), composite weight (for g)
  // and composite momentum (for C^T qdot).
  double m = 0.0;
  Vec3 h = Vec3::Zero();
  Mat3 K = Mat3::Zero();
  Vec6 H = Vec6::Zero();
  const Vec3& a_g = model.gravity_B;
  for (int j = n - 1; j >= 0; --j) {
    const double mj = model.bodies[j].mass;
    const Vec3 hj = mj * ws.com_B[j];
    const Mat3 Kj = inertiaAboutOrigin(model, ws, j);
    m += mj;
    h += hj;
    K += Kj;
    H += inertiaTimes(mj, hj, Kj, ws.v[j]);
    const Vec6 Fj = inertiaTimes(m, h, K, ws.S[j]);
    for (int i = 0; i <= j; ++i) {
      const double Mij = ws.S[i].dot(Fj);
      M(i, j) = Mij;
      M(j, i) = Mij;
    }
    const double g_j = -ws.z_B[j].dot((h - m * ws.T_B_L[j].p).cross(a_g));
    beta[j] = g_j - crossMotion(ws.v[j], ws.S[j]).dot(H);
  }
  if (friction.viscous.size() == n || friction.coulomb.size() == n) {
    VecN tf;
    frictionTorque(friction, qdot, tf);
    beta += tf;
  }
}

}  // namespace contact
