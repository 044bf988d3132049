// The inner loop of contact-sim's Pinocchio plant (contact_tools/plant.py,
// Plant.acceleration and Plant.step) in C++, for contact_tools/fastplant.py.
//
// The same operations in the same order as the Python reference path: RK4
// with Pinocchio's ABA (external force on one joint, in its LOCAL frame) at
// each stage, the contact force rotated into the joint frame at the stage's
// configuration, the friction viscous * v + coulomb * tanh(v / smoothing).
// The model comes from the Python side as Pinocchio's own text serialization
// (Model.saveToString), so the armature and any mismatched inertias are
// exactly the plant's.  Built against the Pinocchio headers of the pin wheel
// that the Python side imports (fastplant.py compiles it); a plain C ABI for
// ctypes, no exception crosses it.
#include <cmath>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

namespace {

using Vec = Eigen::VectorXd;
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using RowMat3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

struct ScriptedForce {
  bool present = false;
  int joint_id = 0;
  bool base_direction = true;  // d_ constant in the base frame, else the link frame
  Vec3 d = Vec3::Zero();
  Mat3 S_p_J = Mat3::Zero();  // moment = S(p_J) f_J
  Mat3 R_J_L = Mat3::Identity();
  double magnitude = 0.0, onset = 0.0, ramp = 0.0, end = 0.0;

  // ContactForce.magnitude_at for a float t (the integrator's path).
  double magnitude_at(double t) const {
    if (t <= onset || t >= end) return 0.0;
    if (ramp > 0.0) {
      const double shape = std::min(std::min((t - onset) / ramp, (end - t) / ramp), 1.0);
      return magnitude * shape;
    }
    return magnitude;
  }
  // ContactForce.active_between.
  bool active_between(double t0, double t1) const { return magnitude > 0.0 && t1 > onset && t0 < end; }
};

struct FastPlant {
  pinocchio::Model model;
  pinocchio::Data data, fk_data;
  std::vector<pinocchio::Force> fext;
  Vec viscous, coulomb;
  double smoothing = 1.0;
  bool has_friction = false;
  ScriptedForce force;
  // The contact point for the truth (sim.py's contact_jacobian).
  int frame_id = -1;
  Vec3 point_L = Vec3::Zero();
  pinocchio::Data kin_data;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_c;
  // Stage buffers (sized once).
  Vec tau_net, a1, a2, a3, a4, q2, v2, q3, v3, q4, v4;
  // The controller (plant.py): 0 none, 1 ComputedTorqueController, 2
  // GearedJointController, on its own model (the nominal one, with the
  // rotor inertia for the geared plant).
  int controller = 0;
  pinocchio::Model control_model;
  pinocchio::Data control_data;
  Vec kp, kd, a_ref;

  explicit FastPlant(const std::string& text) {
    model.loadFromString(text);
    data = pinocchio::Data(model);
    fk_data = pinocchio::Data(model);
    kin_data = pinocchio::Data(model);
    fext.assign(static_cast<std::size_t>(model.njoints), pinocchio::Force::Zero());
    const int n = model.nv;
    viscous = Vec::Zero(n);
    coulomb = Vec::Zero(n);
    J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, n);
    J_c = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, n);
    for (Vec* x : {&tau_net, &a1, &a2, &a3, &a4, &q2, &v2, &q3, &v3, &q4, &v4}) *x = Vec::Zero(n);
  }

  // Plant.acceleration: qdd into out.
  template <typename VQ, typename VV>
  void acceleration(double t, const VQ& q, const VV& v, const Vec& tau, bool with_force, Vec& out) {
    if (has_friction) {
      tau_net = tau - (viscous.cwiseProduct(v) + coulomb.cwiseProduct((v.array() / smoothing).tanh().matrix()));
    } else {
      tau_net = tau;
    }
    if (with_force && force.present) {
      const int jid = force.joint_id;
      pinocchio::forwardKinematics(model, fk_data, q);
      const Mat3& R_B_J = fk_data.oMi[static_cast<std::size_t>(jid)].rotation();
      const double mag = force.magnitude_at(t);
      const Vec3 f = mag * force.d;
      const Vec3 f_J = force.base_direction ? Vec3(R_B_J.transpose() * f) : Vec3(force.R_J_L * f);
      fext[static_cast<std::size_t>(jid)] = pinocchio::Force(f_J, force.S_p_J * f_J);
      out = pinocchio::aba(model, data, q, v, tau_net, fext);
    } else {
      out = pinocchio::aba(model, data, q, v, tau_net);
    }
  }

  // Plant.step: one RK4 step of length h from (q, v) at t, in place.
  void step(double t, Eigen::Ref<Vec> q, Eigen::Ref<Vec> v, const Vec& tau, double h) {
    const bool with_force = force.present && force.active_between(t, t + h);
    const double h2 = 0.5 * h;
    acceleration(t, q, v, tau, with_force, a1);
    q2 = q + h2 * v;
    v2 = v + h2 * a1;
    acceleration(t + h2, q2, v2, tau, with_force, a2);
    q3 = q + h2 * v2;
    v3 = v + h2 * a2;
    acceleration(t + h2, q3, v3, tau, with_force, a3);
    q4 = q + h * v3;
    v4 = v + h * a3;
    acceleration(t + h, q4, v4, tau, with_force, a4);
    const double h6 = h / 6.0;
    q4 = q + h6 * (v + 2.0 * v2 + 2.0 * v3 + v4);  // q4 is free again
    v = v + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    q = q4;
  }
};

void set_error(char* err, int len, const char* what) {
  if (err != nullptr && len > 0) std::snprintf(err, static_cast<std::size_t>(len), "%s", what);
}

}  // namespace

extern "C" {

void* fp_create(const char* model_text, char* err, int errlen) {
  try {
    return new FastPlant(std::string(model_text));
  } catch (const std::exception& e) {
    set_error(err, errlen, e.what());
  } catch (...) {
    set_error(err, errlen, "unknown error");
  }
  return nullptr;
}

void fp_destroy(void* p) { delete static_cast<FastPlant*>(p); }

int fp_nv(void* p) { return static_cast<FastPlant*>(p)->model.nv; }

int fp_njoints(void* p) { return static_cast<FastPlant*>(p)->model.njoints; }

void fp_set_friction(void* p, int has_friction, const double* viscous, const double* coulomb, double smoothing) {
  auto& s = *static_cast<FastPlant*>(p);
  const int n = s.model.nv;
  s.has_friction = has_friction != 0;
  s.viscous = Eigen::Map<const Vec>(viscous, n);
  s.coulomb = Eigen::Map<const Vec>(coulomb, n);
  s.smoothing = smoothing;
}

// d: (3,); S_p_J, R_J_L: 3x3 row-major.
void fp_set_force(void* p, int joint_id, int base_direction, const double* d, const double* S_p_J, const double* R_J_L,
                  double magnitude, double onset, double ramp, double end) {
  auto& f = static_cast<FastPlant*>(p)->force;
  f.present = true;
  f.joint_id = joint_id;
  f.base_direction = base_direction != 0;
  f.d = Eigen::Map<const Vec3>(d);
  f.S_p_J = Eigen::Map<const RowMat3>(S_p_J);
  f.R_J_L = Eigen::Map<const RowMat3>(R_J_L);
  f.magnitude = magnitude;
  f.onset = onset;
  f.ramp = ramp;
  f.end = end;
}

// The frame and the point (link frame, m) of the contact truth.
void fp_set_contact_point(void* p, int frame_id, const double* point_L) {
  auto& s = *static_cast<FastPlant*>(p);
  s.frame_id = frame_id;
  s.point_L = Eigen::Map<const Vec3>(point_L);
}

// The truth of a sample at (t, q), as sim.py computes it with
// contact_jacobian and ContactForce.force_base: the point p_B (3,), m, the
// force f_B (3,), N, and tau_ext = J_c^T f_B (nv), N m. Returns 0, or -1
// without a contact point.
int fp_truth(void* p, double t, const double* q, double* point_base, double* force_base, double* tau_ext) {
  auto& s = *static_cast<FastPlant*>(p);
  if (s.frame_id < 0 || !s.force.present) return -1;
  const int n = s.model.nv;
  const Vec qv = Eigen::Map<const Vec>(q, n);
  const auto fid = static_cast<pinocchio::FrameIndex>(s.frame_id);
  s.J.setZero();
  pinocchio::computeFrameJacobian(s.model, s.kin_data, qv, fid, pinocchio::LOCAL_WORLD_ALIGNED, s.J);
  const pinocchio::SE3& oMf = s.kin_data.oMf[fid];
  const Vec3 p_B = oMf.act(s.point_L);
  const Vec3 r = p_B - oMf.translation();
  s.J_c = s.J.topRows<3>() - pinocchio::skew(r) * s.J.bottomRows<3>();
  const Vec3 f = s.force.magnitude_at(t) * s.force.d;
  const Vec3 f_B = s.force.base_direction ? f : Vec3(oMf.rotation() * f);
  Eigen::Map<Vec3>{point_base} = p_B;
  Eigen::Map<Vec3>{force_base} = f_B;
  Eigen::Map<Vec>{tau_ext, n} = s.J_c.transpose() * f_B;
  return 0;
}

// Plant.acceleration(t, q, v, tau, with_force) into out (size nv).
void fp_acceleration(void* p, double t, const double* q, const double* v, const double* tau, int with_force,
                     double* out) {
  auto& s = *static_cast<FastPlant*>(p);
  const int n = s.model.nv;
  const Vec qv = Eigen::Map<const Vec>(q, n), vv = Eigen::Map<const Vec>(v, n);
  const Vec tv = Eigen::Map<const Vec>(tau, n);
  s.acceleration(t, qv, vv, tv, with_force != 0, s.a4);
  Eigen::Map<Vec>(out, n) = s.a4;
}

// The substeps of one sample period: for i in 0..count-1,
// (q, v) = Plant.step(t0 + i * h, q, v, tau, h); q and v in place.
void fp_advance(void* p, double t0, double* q, double* v, const double* tau, double h, int count) {
  auto& s = *static_cast<FastPlant*>(p);
  const int n = s.model.nv;
  Vec qv = Eigen::Map<Vec>(q, n), vv = Eigen::Map<Vec>(v, n);
  const Vec tv = Eigen::Map<const Vec>(tau, n);
  for (int i = 0; i < count; ++i) s.step(t0 + i * h, qv, vv, tv, h);
  Eigen::Map<Vec>(q, n) = qv;
  Eigen::Map<Vec>(v, n) = vv;
}

// One sample of sim.py's Simulation.samples in one call: qdd =
// Plant.acceleration(t, q, v, tau, force present) into qdd; with a force the
// truth at (t, q) as fp_truth (else those outputs are left alone); then
// fp_advance(t, q, v, tau, h, count) in place.
void fp_sample(void* p, double t, double* q, double* v, const double* tau, double h, int count, double* qdd,
               double* point_base, double* force_base, double* tau_ext) {
  auto& s = *static_cast<FastPlant*>(p);
  const int n = s.model.nv;
  if (s.force.present && s.frame_id >= 0) fp_truth(p, t, q, point_base, force_base, tau_ext);
  // The first RK4 stage of the first substep is Plant.acceleration with
  // the same arguments when the step's force flag is the sample's (no force,
  // or a force active over the step): take it from there.
  const bool same = count > 0 && (!s.force.present || s.force.active_between(t, t + h));
  if (!same) fp_acceleration(p, t, q, v, tau, s.force.present ? 1 : 0, qdd);
  Vec qv = Eigen::Map<Vec>(q, n), vv = Eigen::Map<Vec>(v, n);
  const Vec tv = Eigen::Map<const Vec>(tau, n);
  for (int i = 0; i < count; ++i) {
    s.step(t + i * h, qv, vv, tv, h);
    if (i == 0 && same) Eigen::Map<Vec>{qdd, n} = s.a1;
  }
  Eigen::Map<Vec>(q, n) = qv;
  Eigen::Map<Vec>(v, n) = vv;
}

// The controller of sim.py: control_text is the controller's model
// (Model.saveToString), type 1 computed torque (tau = RNEA(q, v, qdd_d +
// kp e + kd e_dot)), 2 geared joint PD (tau = RNEA(q, v, qdd_d) + kp e + kd
// e_dot). Returns 0, or -1 (message in err) if the model does not load.
int fp_set_controller(void* p, const char* control_text, int type, const double* kp, const double* kd, char* err,
                      int errlen) {
  auto& s = *static_cast<FastPlant*>(p);
  try {
    s.control_model.loadFromString(std::string(control_text));
    if (s.control_model.nv != s.model.nv) throw std::runtime_error("controller model size differs");
    s.control_data = pinocchio::Data(s.control_model);
  } catch (const std::exception& e) {
    set_error(err, errlen, e.what());
    return -1;
  }
  const int n = s.model.nv;
  s.controller = type;
  s.kp = Eigen::Map<const Vec>(kp, n);
  s.kd = Eigen::Map<const Vec>(kd, n);
  s.a_ref = Vec::Zero(n);
  return 0;
}

// Samples k0 .. k0 + count - 1 of Simulation.samples (k_total in all, the
// last one not stepped): per sample at t = k dt, from the state (q, v)
// (in place, the state after the last sample's substeps on return), the
// measured q_meas = round(q / quantum) quantum (quantum > 0) and v_meas =
// v + vel_noise, the command of the controller on (q, v) (feedback_true) or
// on the measured state, then fp_sample. Inputs and outputs are row-major
// (count, nv) arrays, point_base and force_base (count, 3) (left alone
// without a force). Returns 0, or -1 without a controller.
int fp_run(void* p, int k0, int count, int k_total, double dt, double h, int substeps, double quantum,
           int feedback_true, double* q, double* v, const double* q_des, const double* qd_des, const double* qdd_des,
           const double* vel_noise, double* q_true, double* v_true, double* q_meas, double* v_meas, double* tau_cmd,
           double* qdd, double* point_base, double* force_base, double* tau_ext) {
  auto& s = *static_cast<FastPlant*>(p);
  if (s.controller == 0) return -1;
  const int n = s.model.nv;
  Eigen::Map<Vec> qs(q, n), vs(v, n);
  Vec qm(n), vm(n), tau(n);
  for (int j = 0; j < count; ++j) {
    const int k = k0 + j;
    const double t = static_cast<double>(k) * dt;
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(j) * n;
    if (quantum > 0.0) {
      for (int i = 0; i < n; ++i) qm(i) = std::nearbyint(qs(i) / quantum) * quantum;
    } else {
      qm = qs;
    }
    vm = vs + Eigen::Map<const Vec>(vel_noise + o, n);
    // The desired position, velocity and acceleration of the trajectory.
    const Eigen::Map<const Vec> pos_d(q_des + o, n), vel_d(qd_des + o, n), acc_d(qdd_des + o, n);
    const Vec qc = feedback_true ? Vec(qs) : qm;
    const Vec vc = feedback_true ? Vec(vs) : vm;
    if (s.controller == 1) {
      s.a_ref = acc_d + s.kp.cwiseProduct(pos_d - qc) + s.kd.cwiseProduct(vel_d - vc);
      tau = pinocchio::rnea(s.control_model, s.control_data, qc, vc, s.a_ref);
    } else {
      s.a_ref = acc_d;
      tau = pinocchio::rnea(s.control_model, s.control_data, qc, vc, s.a_ref);
      tau = tau + s.kp.cwiseProduct(pos_d - qc) + s.kd.cwiseProduct(vel_d - vc);
    }
    Eigen::Map<Vec>{q_true + o, n} = qs;
    Eigen::Map<Vec>{v_true + o, n} = vs;
    Eigen::Map<Vec>{q_meas + o, n} = qm;
    Eigen::Map<Vec>{v_meas + o, n} = vm;
    Eigen::Map<Vec>{tau_cmd + o, n} = tau;
    fp_sample(p, t, q, v, tau.data(), h, k + 1 < k_total ? substeps : 0, qdd + o, point_base + 3 * j,
              force_base + 3 * j, tau_ext + o);
  }
  return 0;
}

}  // extern "C"
