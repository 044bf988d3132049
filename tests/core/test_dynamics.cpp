// Dynamics: internal consistency (finite differences, energy, skew symmetry).
// The cross-check against Pinocchio is tests/python/test_dynamics_pinocchio.py.
#include <gtest/gtest.h>

#include <random>

#include <Eigen/Eigenvalues>

#include "contact/dynamics.hpp"

namespace contact {
namespace {

const std::string kUrdf = std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/lwr4plus.urdf";

class DynamicsTest : public ::testing::Test {
 protected:
  DynamicsTest() : model_(loadUrdf(kUrdf)), ws_(model_), rng_(42) {}
  VecN randomVec(double lo, double hi) {
    std::uniform_real_distribution<double> u(lo, hi);
    VecN x(model_.n());
    for (int i = 0; i < model_.n(); ++i) x[i] = u(rng_);
    return x;
  }
  MatN inertia(const VecN& q) {
    forwardKinematics(model_, q, ws_);
    MatN M;
    inertiaMatrix(model_, ws_, M);
    return M;
  }
  RobotModel model_;
  DynamicsWorkspace ws_;
  std::mt19937 rng_;
};

TEST_F(DynamicsTest, LoadsTheReferenceChain) {
  ASSERT_EQ(model_.n(), 7);
  EXPECT_EQ(model_.root_link, "lwr_base");
  EXPECT_EQ(model_.links[0].link_name, "lwr_link_1");
  EXPECT_EQ(model_.links[6].joint_name, "lwr_joint_7");
  EXPECT_NEAR(model_.links[1].axis.y(), -1.0, 1e-15);
  double total = 0.0;
  for (const Link& b : model_.links) total += b.mass;
  EXPECT_NEAR(total, 14.2, 1e-9);  // links 1..7 of the generated model
  // The fixed flange is folded into link 7, which keeps its one mesh.
  EXPECT_EQ(model_.links[6].meshes.size(), 1u);
}

TEST_F(DynamicsTest, ForwardKinematicsAtZeroIsTheStraightArm) {
  forwardKinematics(model_, VecN::Zero(7), ws_);
  EXPECT_NEAR(ws_.T_B_L[1].p.z(), 0.3105, 1e-12);          // shoulder
  EXPECT_NEAR(ws_.T_B_L[3].p.z(), 0.3105 + 0.40, 1e-12);   // elbow
  EXPECT_NEAR(ws_.T_B_L[5].p.z(), 0.3105 + 0.79, 1e-12);   // wrist
  EXPECT_NEAR(ws_.T_B_L[6].p.z(), 0.3105 + 0.868, 1e-12);  // flange
}

TEST_F(DynamicsTest, PointJacobianMatchesFiniteDifferences) {
  for (int trial = 0; trial < 50; ++trial) {
    const VecN q = randomVec(-2.0, 2.0);
    const int link = trial % 7;
    const Vec3 p_L(0.03, -0.05, 0.1);
    forwardKinematics(model_, q, ws_);
    Mat3N J;
    pointJacobian(model_, ws_, link, ws_.T_B_L[link] * p_L, J);
    Mat6N J6;
    linkJacobian(model_, ws_, link, J6);
    const double h = 1e-7;
    for (int j = 0; j < 7; ++j) {
      VecN qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      forwardKinematics(model_, qp, ws_);
      const Vec3 pp = ws_.T_B_L[link] * p_L, op = ws_.T_B_L[link].p;
      forwardKinematics(model_, qm, ws_);
      const Vec3 pm = ws_.T_B_L[link] * p_L, om = ws_.T_B_L[link].p;
      EXPECT_LT((J.col(j) - (pp - pm) / (2 * h)).norm(), 1e-8);
      EXPECT_LT((J6.col(j).head<3>() - (op - om) / (2 * h)).norm(), 1e-8);
    }
  }
}

TEST_F(DynamicsTest, InertiaMatrixIsSymmetricPositiveDefiniteAndGivesKineticEnergy) {
  for (int trial = 0; trial < 100; ++trial) {
    const VecN q = randomVec(-2.5, 2.5), qd = randomVec(-1.0, 1.0);
    const MatN M = inertia(q);
    EXPECT_LT((M - M.transpose()).norm(), 1e-14);
    Eigen::SelfAdjointEigenSolver<MatN> es(M);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
    // Kinetic energy summed link by link from the link Jacobians.
    double T = 0.0;
    for (int b = 0; b < 7; ++b) {
      Mat3N Jc;
      pointJacobian(model_, ws_, b, ws_.com_B[b], Jc);
      Mat6N J6;
      linkJacobian(model_, ws_, b, J6);
      const Vec3 vc = Jc * qd, w = J6.bottomRows<3>() * qd;
      const Mat3& R = ws_.T_B_L[b].R;
      const Mat3 I_c = R * model_.links[b].inertia * R.transpose();  // about the COM, base axes
      T += 0.5 * model_.links[b].mass * vc.squaredNorm() + 0.5 * w.dot(I_c * w);
      // The workspace's inertia about the base origin is I_c moved by the parallel-axis theorem.
      const Mat3 Sc = skew(ws_.com_B[b]);
      EXPECT_LT((ws_.K_B[b] - (I_c - model_.links[b].mass * Sc * Sc)).norm(), 1e-13);
    }
    EXPECT_NEAR(0.5 * qd.dot(M * qd), T, 1e-12 * (1.0 + T));
  }
}

TEST_F(DynamicsTest, GravityIsTheGradientOfPotentialEnergy) {
  auto potential = [&](const VecN& q) {
    forwardKinematics(model_, q, ws_);
    EXPECT_FALSE(ws_.mass_current);  // new poses: the mass properties are stale ...
    massProperties(model_, ws_);
    EXPECT_TRUE(ws_.mass_current);  // ... until computed
    double U = 0.0;
    for (int b = 0; b < 7; ++b) U -= model_.links[b].mass * model_.gravity_B.dot(ws_.com_B[b]);
    return U;
  };
  for (int trial = 0; trial < 50; ++trial) {
    const VecN q = randomVec(-2.5, 2.5);
    forwardKinematics(model_, q, ws_);
    VecN g;
    gravityTorque(model_, ws_, g);
    for (int j = 0; j < 7; ++j) {
      VecN qp = q, qm = q;
      qp[j] += 1e-6;
      qm[j] -= 1e-6;
      EXPECT_NEAR(g[j], (potential(qp) - potential(qm)) / 2e-6, 1e-7);
    }
  }
}

TEST_F(DynamicsTest, CoriolisMatrixIsConsistentAndMdotMinus2CIsSkew) {
  for (int trial = 0; trial < 50; ++trial) {
    const VecN q = randomVec(-2.5, 2.5), qd = randomVec(-1.5, 1.5);
    forwardKinematics(model_, q, ws_);
    velocities(model_, qd, ws_);
    MatN C;
    coriolisMatrix(model_, ws_, C);
    VecN Cqd, CTqd;
    coriolisTorque(model_, ws_, Cqd);
    coriolisTransposeTorque(model_, ws_, CTqd);
    const double scale = 1.0 + Cqd.norm();
    EXPECT_LT((C * qd - Cqd).norm(), 1e-12 * scale);
    EXPECT_LT((C.transpose() * qd - CTqd).norm(), 1e-12 * scale);
    // Mdot along qdot by central differences.
    const double h = 1e-6;
    const MatN Mdot = (inertia(q + h * qd) - inertia(q - h * qd)) / (2 * h);
    const MatN N = Mdot - 2.0 * C;
    EXPECT_LT((N + N.transpose()).norm(), 1e-7 * (1.0 + Mdot.norm()));
  }
}

TEST_F(DynamicsTest, ResidualTermsMatchTheSeparateCalls) {
  FrictionConfig fr;
  fr.viscous = VecN::Constant(7, 0.5);
  fr.coulomb = VecN::Constant(7, 0.2);
  for (int trial = 0; trial < 50; ++trial) {
    const VecN q = randomVec(-2.5, 2.5), qd = randomVec(-1.5, 1.5);
    MatN M;
    VecN beta;
    residualTerms(model_, fr, q, qd, ws_, M, beta);
    const MatN M2 = inertia(q);
    velocities(model_, qd, ws_);
    VecN g, CTqd, tf;
    gravityTorque(model_, ws_, g);
    coriolisTransposeTorque(model_, ws_, CTqd);
    frictionTorque(fr, qd, tf);
    EXPECT_LT((M - M2).norm(), 1e-14);
    EXPECT_LT((beta - (g - CTqd + tf)).norm(), 1e-12);
  }
}

TEST_F(DynamicsTest, RegressorTimesUrdfParametersIsInverseDynamics) {
  // Y(q, qd, qdd) pi_urdf = M qdd + C qd + g on random states, to 1e-10 N m.
  VecParams pi;
  inertialParameters(model_, pi);
  ASSERT_EQ(pi.size(), 70);
  EXPECT_NEAR(pi[0], model_.links[0].mass, 1e-15);
  double worst = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    const VecN q = randomVec(-2.5, 2.5), qd = randomVec(-2.0, 2.0), qdd = randomVec(-10.0, 10.0);
    forwardKinematics(model_, q, ws_);
    velocities(model_, qd, ws_);
    MatRegressor Y;
    jointTorqueRegressor(model_, ws_, qdd, Y);
    ASSERT_EQ(Y.rows(), 7);
    ASSERT_EQ(Y.cols(), 70);
    MatN M;
    VecN g, Cqd;
    inertiaMatrix(model_, ws_, M);
    gravityTorque(model_, ws_, g);
    coriolisTorque(model_, ws_, Cqd);
    const VecN tau = M * qdd + Cqd + g;
    const VecN tau_Y = Y * pi;
    worst = std::max(worst, (tau_Y - tau).cwiseAbs().maxCoeff());
    // Link b's parameters do not act on joints after b.
    for (int b = 0; b < 7; ++b)
      for (int j = b + 1; j < 7; ++j) EXPECT_EQ(Y.block(j, 10 * b, 1, 10).norm(), 0.0);
  }
  EXPECT_LT(worst, 1e-10) << "largest |Y pi - RNEA| " << worst << " N m";
}

TEST_F(DynamicsTest, RegressorAllocatesNothing) {
  const VecN q = randomVec(-2.5, 2.5), qd = randomVec(-2.0, 2.0), qdd = randomVec(-10.0, 10.0);
  MatRegressor Y;
  forwardKinematics(model_, q, ws_);
  velocities(model_, qd, ws_);
  Eigen::internal::set_is_malloc_allowed(false);
  jointTorqueRegressor(model_, ws_, qdd, Y);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(Y.rows(), 7);
}

}  // namespace
}  // namespace contact

namespace contact {
namespace {

// Forward kinematics and mass properties against a plain composition of
// poses, T_B_L = T_B_parent T_parent_joint Rot(axis, q) (Eigen's AngleAxis),
// on the LWR4+ (axes along +-e_k, identity joint rotations: the plane-rotation
// path) and on the same chain with tilted joint frames and oblique axes (the
// general path).
void expectForwardKinematicsMatchesComposition(const RobotModel& model, bool expect_aligned) {
  DynamicsWorkspace ws(model);
  for (int i = 0; i < model.n(); ++i) EXPECT_EQ(ws.axis_index[i] >= 0, expect_aligned) << "joint " << i;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 100; ++trial) {
    VecN q(model.n());
    for (int i = 0; i < model.n(); ++i) q[i] = u(rng);
    forwardKinematics(model, q, ws);
    massProperties(model, ws);
    Pose T;  // base
    for (int i = 0; i < model.n(); ++i) {
      const Link& b = model.links[i];
      const Pose T_J = T * b.T_parent_joint;
      T = T_J * Pose{Eigen::AngleAxisd(q[i], b.axis).toRotationMatrix(), Vec3::Zero()};
      EXPECT_LT((ws.T_B_L[i].R - T.R).norm(), 1e-14) << "link " << i;
      EXPECT_LT((ws.T_B_L[i].p - T.p).norm(), 1e-14) << "link " << i;
      EXPECT_LT((ws.z_B[i] - T_J.R * b.axis).norm(), 1e-14) << "link " << i;
      const Vec3 c = T * b.com;
      const Mat3 Sc = skew(c);
      const Mat3 K = T.R * b.inertia * T.R.transpose() - b.mass * Sc * Sc;
      EXPECT_LT((ws.com_B[i] - c).norm(), 1e-14) << "link " << i;
      EXPECT_LT((ws.K_B[i] - K).norm(), 1e-13 * (1.0 + K.norm())) << "link " << i;
    }
  }
}

TEST(ForwardKinematics, AlignedAxesMatchTheComposition) {
  expectForwardKinematicsMatchesComposition(loadUrdf(kUrdf), true);
}

TEST(ForwardKinematics, ObliqueAxesAndTiltedJointFramesMatchTheComposition) {
  RobotModel model = loadUrdf(kUrdf);
  for (int i = 0; i < model.n(); ++i) {
    Link& b = model.links[i];
    b.axis = Vec3(0.3 * i - 1.0, 1.0, 0.5).normalized();
    b.T_parent_joint.R = Eigen::AngleAxisd(0.2 + 0.1 * i, Vec3(1.0, -0.5, 0.25).normalized()).toRotationMatrix();
  }
  expectForwardKinematicsMatchesComposition(model, false);
  // And the dynamics on that chain stay consistent: M from the composite
  // inertias equals sum_b J_b^T I_b J_b.
  DynamicsWorkspace ws(model);
  VecN q = VecN::Constant(model.n(), 0.4);
  forwardKinematics(model, q, ws);
  MatN M;
  inertiaMatrix(model, ws, M);
  MatN M_ref = MatN::Zero(model.n(), model.n());
  for (int b = 0; b < model.n(); ++b) {
    Mat3N Jc;
    pointJacobian(model, ws, b, ws.com_B[b], Jc);
    Mat6N J6;
    linkJacobian(model, ws, b, J6);
    const Mat3 I_c = ws.T_B_L[b].R * model.links[b].inertia * ws.T_B_L[b].R.transpose();
    M_ref += model.links[b].mass * Jc.transpose() * Jc + J6.bottomRows<3>().transpose() * I_c * J6.bottomRows<3>();
  }
  EXPECT_LT((M - M_ref).norm(), 1e-12 * M_ref.norm());
}

}  // namespace
}  // namespace contact
