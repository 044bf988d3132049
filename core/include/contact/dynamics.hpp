#pragma once
/// \file dynamics.hpp
/// Rigid-link kinematics and dynamics of a serial chain, in the base frame B.
///
/// Model / workspace split: the RobotModel is immutable; DynamicsWorkspace is
/// built once from it and reused every cycle.  No call here allocates.
/// Spatial vectors are (angular; linear) about the base origin, so composite
/// quantities of a subtree are plain sums and no frame changes are needed.

#include "contact/robot_model.hpp"
#include "contact/types.hpp"

namespace contact {

/// Viscous and Coulomb joint friction, tau_fric = Fv qdot + Fc tanh(qdot / v_eps).
struct FrictionConfig {
  VecN viscous;                      ///< Fv per joint, N m s/rad (size n; empty = none)
  VecN coulomb;                      ///< Fc per joint, N m (size n; empty = none)
  double smoothing_velocity = 0.01;  ///< v_eps, rad/s
};

/// Per-cycle kinematic and dynamic state of the chain.
struct DynamicsWorkspace {
  explicit DynamicsWorkspace(const RobotModel& model);

  int n = 0;
  // Forward kinematics (after forwardKinematics()).
  Pose T_B_L[kMaxJoints];  ///< link frames in base frame
  Vec3 z_B[kMaxJoints];    ///< joint axes, base frame (unit)
  // Mass properties at those poses (after massProperties(), which every
  // dynamics call below makes when forwardKinematics() has run since).
  Vec3 com_B[kMaxJoints];     ///< link centres of mass, base frame
  Mat3 K_B[kMaxJoints];       ///< link rotational inertia about the BASE ORIGIN, base-frame axes
  bool mass_current = false;  ///< com_B and K_B are those of the current poses
  // Velocity-dependent terms (after velocities()).
  Vec6 S[kMaxJoints];  ///< joint motion subspace, spatial about base origin
  Vec6 v[kMaxJoints];  ///< link spatial velocity
  // Scratch.
  Vec6 F[kMaxJoints];
  // The chain's structure, fixed at construction (forwardKinematics uses it
  // to skip work that does not depend on q).
  bool joint_rotation_identity[kMaxJoints];  ///< T_parent_joint.R is exactly the identity
  signed char axis_index[kMaxJoints];        ///< the axis is +-e_k: k (0, 1, 2); -1: another axis
  double axis_sign[kMaxJoints];              ///< +1 or -1 for an aligned axis
};

/// Forward kinematics: link poses, joint axes and motion subspaces in the
/// base frame.  q: size n, rad.
void forwardKinematics(const RobotModel& model, const VecN& q, DynamicsWorkspace& ws);

/// Centres of mass and inertias about the base origin at the current poses
/// (ws.com_B, ws.K_B).  Needs forwardKinematics(); the dynamics functions
/// below call it themselves when the poses changed since.
void massProperties(const RobotModel& model, DynamicsWorkspace& ws);

/// Geometric Jacobian of link i's frame origin in base coordinates (6 x n:
/// linear rows, then angular).  Needs forwardKinematics().
void linkJacobian(const RobotModel& model, const DynamicsWorkspace& ws, int link, Mat6N& J);

/// Linear Jacobian J_c^L of a point fixed on link i, given in base coordinates
/// (3 x n, m/rad).  Needs forwardKinematics().
void pointJacobian(const RobotModel& model, const DynamicsWorkspace& ws, int link, const Vec3& p_B, Mat3N& J);

/// Joint-space inertia matrix M(q) (n x n, kg m^2), composite rigid links.
/// Needs forwardKinematics().
void inertiaMatrix(const RobotModel& model, DynamicsWorkspace& ws, MatN& M);

/// Gravity torque g(q) (size n, N m), for model.gravity_B.  Needs forwardKinematics().
void gravityTorque(const RobotModel& model, DynamicsWorkspace& ws, VecN& g);

/// Spatial velocities of all links.  qdot: size n, rad/s.  Needs forwardKinematics().
void velocities(const RobotModel& model, const VecN& qdot, DynamicsWorkspace& ws);

/// Coriolis and centrifugal torque C(q, qdot) qdot (size n, N m).  Needs velocities().
void coriolisTorque(const RobotModel& model, DynamicsWorkspace& ws, VecN& Cqd);

/// C^T(q, qdot) qdot (size n, N m) for the factorisation with Mdot - 2C skew
/// (the term the momentum residual needs, eq. 2).  O(n): (C^T qdot)_j =
/// (v_j x S_j) . H_j with H_j the momentum of the subtree at j.  Needs velocities().
void coriolisTransposeTorque(const RobotModel& model, DynamicsWorkspace& ws, VecN& CTqd);

/// The Coriolis matrix C(q, qdot) (n x n) with Mdot - 2C skew-symmetric,
/// C = sum_b J_b^T (I_b Jdot_b + B(I_b, v_b) J_b) (Echeandia and Wensing's
/// link Coriolis matrix).  O(n^2); for tests and analysis, not the hot loop.
/// Needs velocities().
void coriolisMatrix(const RobotModel& model, DynamicsWorkspace& ws, MatN& C);

/// Friction torque tau_fric (size n, N m) for the model in `cfg`.
void frictionTorque(const FrictionConfig& cfg, const VecN& qdot, VecN& tau_fric);

/// Inertial parameters per link in the joint-torque regressor: Pinocchio's
/// order [m, m c_x, m c_y, m c_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz], the first
/// moment and the inertia about the link frame's origin, link-frame axes.
constexpr int kLinkParameters = 10;
/// Largest number of regressor columns: inertial parameters of every link
/// plus viscous, Coulomb and offset columns per joint.
constexpr int kMaxRegressorColumns = kLinkParameters * kMaxJoints + 3 * kMaxJoints;
/// n x (10 n) joint-torque regressor, stored inline.
using MatRegressor =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kLinkParameters * kMaxJoints>;
/// A vector of all links' inertial parameters (10 n).
using VecParams = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kLinkParameters * kMaxJoints, 1>;

/// The model's inertial parameters (10 n), the order of jointTorqueRegressor's columns.
void inertialParameters(const RobotModel& model, VecParams& pi);

/// Joint-torque regressor Y(q, qdot, qddot) (n x 10 n) with Y pi = M qddot + C qdot + g
/// (inverse dynamics, gravity model.gravity_B) for the parameters pi of
/// inertialParameters (Pinocchio's computeJointTorqueRegressor on the same
/// chain).  Needs velocities() at (q, qdot); qdd: size n, rad/s^2.  No allocation.
void jointTorqueRegressor(const RobotModel& model, const DynamicsWorkspace& ws, const VecN& qdd, MatRegressor& Y);

/// Everything the momentum residual needs in one pass: M(q) and
/// beta(q, qdot) = g(q) - C^T(q, qdot) qdot + tau_fric (eq. 2).
void residualTerms(const RobotModel& model, const FrictionConfig& friction, const VecN& q, const VecN& qdot,
                   DynamicsWorkspace& ws, MatN& M, VecN& beta);

}  // namespace contact
