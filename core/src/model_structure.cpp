#include "contact/model_structure.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>

#include "contact/dynamics.hpp"

namespace contact {

ModelStructure::ModelStructure(const RobotModel& model) : num_joints_(model.n()) {
  // Axis lines at q = 0 suffice: rotations about axes through O keep O fixed.
  DynamicsWorkspace ws(model);
  forwardKinematics(model, VecN::Zero(num_joints_), ws);
  for (int b = 0; b < kMaxJoints; ++b) {
    has_O_[b] = false;
    O_L_[b].setZero();
  }
  for (int b = 1; b < num_joints_; ++b) {
    // O minimises the summed squared distance to the axis lines of joints 0..b.
    Mat3 A = Mat3::Zero();
    Vec3 y = Vec3::Zero();
    for (int j = 0; j <= b; ++j) {
      const Mat3 P = Mat3::Identity() - ws.z_B[j] * ws.z_B[j].transpose();
      A += P;
      y += P * ws.T_B_L[j].p;
    }
    Eigen::SelfAdjointEigenSolver<Mat3> es(A);
    if (es.eigenvalues().minCoeff() < 1e-6) continue;  // parallel axes: no single point
    const Vec3 O = A.ldlt().solve(y);
    double worst = 0.0;
    for (int j = 0; j <= b; ++j) {
      const Vec3 d = O - ws.T_B_L[j].p;
      worst = std::max(worst, (d - ws.z_B[j] * ws.z_B[j].dot(d)).norm());
    }
    if (worst < 1e-6) {
      has_O_[b] = true;
      O_L_[b] = ws.T_B_L[b].R.transpose() * (O - ws.T_B_L[b].p);
    }
  }
}

bool ModelStructure::concurrencyPoint(int link, Vec3* O_L) const {
  if (link < 0 || link >= num_joints_ || !has_O_[link]) return false;
  *O_L = O_L_[link];
  return true;
}

}  // namespace contact
