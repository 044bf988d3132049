#pragma once
/// \file model_structure.hpp
/// What the model's structure leaves unidentifiable: where the axes of
/// joints 1..b+1 all pass through one point O, every point on a line through
/// O explains the same torques (with the force scaled).  Found once, from the
/// model at q = 0.

#include "contact/robot_model.hpp"
#include "contact/types.hpp"

namespace contact {

class ModelStructure {
 public:
  explicit ModelStructure(const RobotModel& model);
  /// Concurrency point of joints 1..link+1 in link's frame, if those axes meet in one point.
  bool concurrencyPoint(int link, Vec3* O_L) const;

 private:
  int num_joints_ = 0;
  bool has_O_[kMaxJoints] = {};
  Vec3 O_L_[kMaxJoints];
};

}  // namespace contact
