#pragma once
/// \file types.hpp
/// Fixed-capacity Eigen types shared by the core.  The joint dimension is
/// known at start-up (from the URDF) and bounded by kMaxJoints, so every
/// per-cycle vector and matrix lives inline: no heap use after start-up.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace contact {

// Naming, once for the whole code base: a "link" in code is the 0-based
// index of a moving link in chain order (link i is moved by joint i; the
// model's RobotModel::links[i]).  Messages carry the 1-based link_index =
// link + 1, with 0 meaning none.  Frame suffixes say where a vector lives:
// p_L in the link's frame, p_B in the base frame, T_B_L the link's pose.

/// Largest number of revolute joints a model may have.
constexpr int kMaxJoints = 12;

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
/// Joint-space vector, size n <= kMaxJoints, stored inline.
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1>;
/// n x n joint-space matrix, stored inline.
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;
/// 6 x n geometric Jacobian (rows: linear velocity, then angular velocity).
using Mat6N = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, kMaxJoints>;
/// 3 x n linear (or angular) Jacobian.
using Mat3N = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, kMaxJoints>;

/// Rigid transform: rotation R and translation p, x_parent = R x_child + p.
struct Pose {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  Vec3 operator*(const Vec3& x) const { return R * x + p; }
  Pose operator*(const Pose& o) const { return Pose{R * o.R, R * o.p + p}; }
  Pose inverse() const { return Pose{R.transpose(), -(R.transpose() * p)}; }
};

/// Skew-symmetric matrix S(v) with S(v) w = v x w.
inline Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

}  // namespace contact
