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
/// Rotation by `angle` about the unit `axis`: Eigen's
/// AngleAxisd(angle, axis).toRotationMatrix(), term for term (so the same
/// bits), written here so that it inlines.
inline void rotationAbout(const Vec3& axis, double angle, Mat3& R) {
  const double s = std::sin(angle);
  const double c = std::cos(angle);
  const double sx = s * axis.x(), sy = s * axis.y(), sz = s * axis.z();
  const double cx = (1.0 - c) * axis.x(), cy = (1.0 - c) * axis.y(), cz = (1.0 - c) * axis.z();
  double tmp = cx * axis.y();
  R(0, 1) = tmp - sz;
  R(1, 0) = tmp + sz;
  tmp = cx * axis.z();
  R(0, 2) = tmp + sy;
  R(2, 0) = tmp - sy;
  tmp = cy * axis.z();
  R(1, 2) = tmp - sx;
  R(2, 1) = tmp + sx;
  R(0, 0) = cx * axis.x() + c;
  R(1, 1) = cy * axis.y() + c;
  R(2, 2) = cz * axis.z() + c;
}
/// Rotational inertia about the base origin of link i (from forwardKinematics).
inline const Mat3& inertiaAboutOrigin(const RobotModel& model, const DynamicsWorkspace& ws, int i) {
  (void)model;
  return ws.K_B[i];
}

}  // namespace

// com_B and K_B for the current poses, computed once per forwardKinematics().
static inline void ensureMass(const RobotModel& model, DynamicsWorkspace& ws) {
  if (!ws.mass_current) massProperties(model, ws);
}

DynamicsWorkspace::DynamicsWorkspace(const RobotModel& model) : n(model.n()) {
  for (int i = 0; i < kMaxJoints; ++i) {
    z_B[i].setZero();
    com_B[i].setZero();
    K_B[i].setZero();
    S[i].setZero();
    v[i].setZero();
    F[i].setZero();
    joint_rotation_identity[i] = false;
    axis_index[i] = -1;
    axis_sign[i] = 1.0;
  }
  for (int i = 0; i < n; ++i) {
    const Link& b = model.links[i];
    joint_rotation_identity[i] = b.T_parent_joint.R == Mat3::Identity();
    for (int k = 0; k < 3; ++k) {
      // Exactly +-e_k (the loader normalises the axis; a URDF's "0 -1 0" stays exact).
      const bool others_zero = b.axis[(k + 1) % 3] == 0.0 && b.axis[(k + 2) % 3] == 0.0;
      if (others_zero && (b.axis[k] == 1.0 || b.axis[k] == -1.0)) {
        axis_index[i] = static_cast<signed char>(k);
        axis_sign[i] = b.axis[k];
      }
    }
  }
}

void forwardKinematics(const RobotModel& model, const VecN& q, DynamicsWorkspace& ws) {
  // Written straight into the workspace, without Pose and Vec6 temporaries:
  // copying those through the stack in 8- and 16-byte pieces stalled store
  // forwarding (perf) and made this about 1.5x Pinocchio's.  The operations
  // and their order are those of parent * T_parent_joint etc., so the outputs
  // are the same bits as before.
  //
  // The joint rotation of an axis along +-e_k of its joint frame (all of the
  // LWR4+'s, as of most published arms) is applied as a plane rotation of
  // two columns, and an identity joint-frame rotation is skipped: 12 instead
  // of 54 multiplications per link; other axes take the general path.
  static const Pose kBase;  // root link = base frame
  ws.mass_current = false;
  for (int i = 0; i < ws.n; ++i) {
    const Link& b = model.links[i];
    const Pose& parent = i == 0 ? kBase : ws.T_B_L[i - 1];
    Pose& T = ws.T_B_L[i];
    T.p.noalias() = parent.R * b.T_parent_joint.p;
    T.p += parent.p;
    const int k = ws.axis_index[i];
    if (k >= 0) {
      // T.R = R_B_J Rot(+-e_k, q): columns u, w of the plane about e_k turn.
      if (ws.joint_rotation_identity[i])
        T.R = parent.R;
      else
        T.R.noalias() = parent.R * b.T_parent_joint.R;
      ws.z_B[i] = ws.axis_sign[i] * T.R.col(k);
      const int u = (k + 1) % 3, w = (k + 2) % 3;
      const double c = std::cos(q[i]), s = ws.axis_sign[i] * std::sin(q[i]);
      const Vec3 cu = T.R.col(u), cw = T.R.col(w);
      T.R.col(u) = c * cu + s * cw;
      T.R.col(w) = c * cw - s * cu;
    } else {
      Mat3 R_B_J;  // joint frame at q = 0
      R_B_J.noalias() = parent.R * b.T_parent_joint.R;
      ws.z_B[i].noalias() = R_B_J * b.axis;
      Mat3 R_J_L;  // joint rotation
      rotationAbout(b.axis, q[i], R_J_L);
      T.R.noalias() = R_B_J * R_J_L;
    }
    // S_i = (z; p x z), the cross product by components (as Eigen's cross).
    const Vec3& z = ws.z_B[i];
    Vec6& S = ws.S[i];
    S[0] = z[0];
    S[1] = z[1];
    S[2] = z[2];
    S[3] = T.p[1] * z[2] - T.p[2] * z[1];
    S[4] = T.p[2] * z[0] - T.p[0] * z[2];
    S[5] = T.p[0] * z[1] - T.p[1] * z[0];
  }
}

void massProperties(const RobotModel& model, DynamicsWorkspace& ws) {
  for (int i = 0; i < ws.n; ++i) {
    const Link& b = model.links[i];
    const Pose& T = ws.T_B_L[i];
    ws.com_B[i].noalias() = T.R * b.com;
    ws.com_B[i] += T.p;
    // About the base origin (parallel axes): R I_c R^T + m (|c|^2 1 - c c^T),
    // so that M, beta and the Coriolis terms use it as it is.
    const Vec3& c = ws.com_B[i];
    Mat3& K = ws.K_B[i];
    K.noalias() = T.R * b.inertia * T.R.transpose();
    const double m = b.mass, mc2 = m * c.squaredNorm();
    K(0, 0) += mc2 - m * c[0] * c[0];
    K(1, 1) += mc2 - m * c[1] * c[1];
    K(2, 2) += mc2 - m * c[2] * c[2];
    const double k01 = m * c[0] * c[1], k02 = m * c[0] * c[2], k12 = m * c[1] * c[2];
    K(0, 1) -= k01;
    K(1, 0) -= k01;
    K(0, 2) -= k02;
    K(2, 0) -= k02;
    K(1, 2) -= k12;
    K(2, 1) -= k12;
  }
  ws.mass_current = true;
}

void linkJacobian(const RobotModel& model, const DynamicsWorkspace& ws, int link, Mat6N& J) {
  (void)model;
  J.resize(6, ws.n);
  const Vec3& p = ws.T_B_L[link].p;
  for (int j = 0; j <= link; ++j) {
    // Column j = (z_j x (p - p_j); z_j), by components (as Eigen's cross)
    // rather than through Vec3 temporaries.
    const Vec3& z = ws.z_B[j];
    const Vec3& p_j = ws.T_B_L[j].p;
    const double dx = p[0] - p_j[0], dy = p[1] - p_j[1], dz = p[2] - p_j[2];
    J(0, j) = z[1] * dz - z[2] * dy;
    J(1, j) = z[2] * dx - z[0] * dz;
    J(2, j) = z[0] * dy - z[1] * dx;
    J(3, j) = z[0];
    J(4, j) = z[1];
    J(5, j) = z[2];
  }
  J.rightCols(ws.n - link - 1).setZero();
}

void pointJacobian(const RobotModel& model, const DynamicsWorkspace& ws, int link, const Vec3& p_B, Mat3N& J) {
  (void)model;
  J.setZero(3, ws.n);
  for (int j = 0; j <= link; ++j) J.col(j) = ws.z_B[j].cross(p_B - ws.T_B_L[j].p);
}

void inertiaMatrix(const RobotModel& model, DynamicsWorkspace& ws, MatN& M) {
  ensureMass(model, ws);
  const int n = ws.n;
  M.resize(n, n);
  double m = 0.0;
  Vec3 h = Vec3::Zero();
  Mat3 K = Mat3::Zero();
  for (int j = n - 1; j >= 0; --j) {
    const double mj = model.links[j].mass;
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
  ensureMass(model, ws);
  const int n = ws.n;
  g.resize(n);
  double m = 0.0;
  Vec3 h = Vec3::Zero();
  const Vec3& a_g = model.gravity_B;
  for (int j = n - 1; j >= 0; --j) {
    m += model.links[j].mass;
    h += model.links[j].mass * ws.com_B[j];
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
  ensureMass(model, ws);
  // Recursive Newton-Euler with zero acceleration and no gravity.
  const int n = ws.n;
  Cqd.resize(n);
  Vec6 a = Vec6::Zero();
  Vec6 vprev = Vec6::Zero();
  for (int i = 0; i < n; ++i) {
    const Vec6 Sqd = ws.v[i] - vprev;  // S_i qdot_i
    a += crossMotion(ws.v[i], Sqd);
    const double mi = model.links[i].mass;
    const Vec3 hi = mi * ws.com_B[i];
    const Mat3& Ki = inertiaAboutOrigin(model, ws, i);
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
  ensureMass(model, ws);
  const int n = ws.n;
  CTqd.resize(n);
  Vec6 H = Vec6::Zero();  // momentum of the subtree, spatial about the origin
  for (int j = n - 1; j >= 0; --j) {
    const double mj = model.links[j].mass;
    H += inertiaTimes(mj, mj * ws.com_B[j], inertiaAboutOrigin(model, ws, j), ws.v[j]);
    CTqd[j] = crossMotion(ws.v[j], ws.S[j]).dot(H);
  }
}

void coriolisMatrix(const RobotModel& model, DynamicsWorkspace& ws, MatN& C) {
  ensureMass(model, ws);
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  const int n = ws.n;
  C.setZero(n, n);
  for (int b = 0; b < n; ++b) {
    const double m = model.links[b].mass;
    const Vec3 h = m * ws.com_B[b];
    const Mat3& K = inertiaAboutOrigin(model, ws, b);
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

void inertialParameters(const RobotModel& model, VecParams& pi) {
  const int n = model.n();
  pi.resize(kLinkParameters * n);
  for (int b = 0; b < n; ++b) {
    const Link& l = model.links[b];
    const Vec3 h = l.mass * l.com;
    const Mat3 Sc = skew(l.com);
    const Mat3 I = l.inertia - l.mass * Sc * Sc;  // about the link origin (parallel axes)
    pi.segment<kLinkParameters>(kLinkParameters * b) << l.mass, h[0], h[1], h[2], I(0, 0), I(0, 1), I(1, 1), I(0, 2),
        I(1, 2), I(2, 2);
  }
}

void jointTorqueRegressor(const RobotModel& model, const DynamicsWorkspace& ws, const VecN& qdd, MatRegressor& Y) {
  const int n = ws.n;
  Y.setZero(n, kLinkParameters * n);
  // Spatial acceleration about the base origin, gravity as a base acceleration.
  Vec6 a = cat(Vec3::Zero(), -model.gravity_B);
  Vec6 vprev = Vec6::Zero();
  for (int b = 0; b < n; ++b) {
    const Vec6& vb = ws.v[b];
    a += ws.S[b] * qdd[b] + crossMotion(vb, vb - vprev);  // d/dt (S_b qd_b) = v_b x S_b qd_b
    vprev = vb;
    // Velocity and acceleration in the link frame (about its origin).
    const Mat3& R = ws.T_B_L[b].R;
    const Vec3& p = ws.T_B_L[b].p;
    const Vec3 w = R.transpose() * ang(vb);
    const Vec3 v = R.transpose() * (lin(vb) - p.cross(ang(vb)));
    const Vec3 wd = R.transpose() * ang(a);
    const Vec3 vd = R.transpose() * (lin(a) - p.cross(ang(a)));
    // Link wrench (moment about the origin; force) = A pi_b, link-frame coordinates:
    //   f = m (vd + w x v) + (wd x h + w x (w x h)),
    //   n = h x (vd + w x v) + I wd + w x (I w).
    Eigen::Matrix<double, 6, kLinkParameters> A;
    const Vec3 ao = vd + w.cross(v);  // acceleration of the link origin
    A.col(0) << 0.0, 0.0, 0.0, ao;
    const Mat3 Hn = -skew(ao);                     // n = Hn h (h x ao)
    const Mat3 Hf = skew(wd) + skew(w) * skew(w);  // f = Hf h
    A.block<3, 3>(0, 1) = Hn;
    A.block<3, 3>(3, 1) = Hf;
    // I x = L(x) [Ixx, Ixy, Iyy, Ixz, Iyz, Izz].
    const auto L = [](const Vec3& x) {
      Eigen::Matrix<double, 3, 6> m;
      m << x[0], x[1], 0.0, x[2], 0.0, 0.0, 0.0, x[0], x[1], 0.0, x[2], 0.0, 0.0, 0.0, 0.0, x[0], x[1], x[2];
      return m;
    };
    A.block<3, 6>(0, 4) = L(wd) + skew(w) * L(w);
    A.block<3, 6>(3, 4).setZero();
    // tau_j = S_j . f_b (power is frame-independent): S_j in the link frame.
    for (int j = 0; j <= b; ++j) {
      const Vec6& S = ws.S[j];
      Vec6 SL;
      SL << R.transpose() * ang(S), R.transpose() * (lin(S) - p.cross(ang(S)));
      Y.block<1, kLinkParameters>(j, kLinkParameters * b).noalias() = SL.transpose() * A;
    }
  }
}

void residualTerms(const RobotModel& model, const FrictionConfig& friction, const VecN& q, const VecN& qdot,
                   DynamicsWorkspace& ws, MatN& M, VecN& beta) {
  forwardKinematics(model, q, ws);
  massProperties(model, ws);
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
    const double mj = model.links[j].mass;
    const Vec3 hj = mj * ws.com_B[j];
    const Mat3& Kj = inertiaAboutOrigin(model, ws, j);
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
