// Pinocchio's dynamics timed with the loop of ../dynamics_timing.hpp, on the
// same states file as bench_dynamics_loop (our library), for the comparison
// printed by bench/run_dynamics_bench.sh.
//
// Built twice against the C++ library inside the pin wheel (a separate
// executable from ours because the wheel bundles its own urdfdom and assimp):
//   bench_pinocchio         with PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION: the
//                           algorithms for double are the wheel's compiled
//                           instances in libpinocchio_default (GCC 14, the
//                           wheel's flags), called as ours are in contact_core;
//   bench_pinocchio_inline  the same algorithms instantiated here from the
//                           headers, by our compiler with our flags.
//
// Rows share the key of the row of ours they are compared with.  '=' rows
// compute the same numbers as ours (their checksums must agree); '~' rows do
// the equivalent work with a different output:
//   M     crba fills the upper triangle only (ours fills both): timed as is,
//         plus a row with the lower triangle copied in.
//   beta  ours is g - C^T qd; Pinocchio has no O(n) call for C^T qd.  The fair
//         equivalent is nonLinearEffects = rnea(q, v, 0) = g + C qd (one
//         forward and one backward pass, as ours); the '=' row builds the
//         O(n^2) Coriolis matrix, which is not a like-for-like algorithm.
//   jacobians  computeJointJacobians fills all joint Jacobians in one pass in
//         data.J (world frame, about the base origin); the '=' row then also
//         extracts each link's 6 x n Jacobian (LOCAL_WORLD_ALIGNED) as ours.
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include "dynamics_timing.hpp"
#include "urdf_model.hpp"

namespace {

using bench_timing::Checksum;
using bench_timing::doNotOptimize;
using bench_timing::Options;
using bench_timing::report;
using bench_timing::timeCalls;
using Matrix6x = pinocchio::Data::Matrix6x;

int run(const Options& opt) {
  const pinocchio::Model model = loadPinocchioModel(opt.urdf_path);
  const int n = model.nv;
  const bench_timing::States states = bench_timing::readStates(opt.states_path);
  if (states.n != n || model.nq != n) {
    std::fprintf(stderr, "%s: states have %d joints, model nq %d nv %d\n", opt.states_path.c_str(), states.n, model.nq,
                 model.nv);
    return 1;
  }
  const int count = states.size();
  std::vector<Eigen::VectorXd> qs, vs;
  for (int k = 0; k < count; ++k) {
    qs.push_back(Eigen::Map<const Eigen::VectorXd>(states.q[k].data(), n));
    vs.push_back(Eigen::Map<const Eigen::VectorXd>(states.qdot[k].data(), n));
  }
  pinocchio::Model model_no_gravity = model;
  model_no_gravity.gravity.setZero();
  pinocchio::Data data(model);
  pinocchio::Data data_no_gravity(model_no_gravity);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd beta(n), tmp(n);
  std::vector<Matrix6x> J(static_cast<std::size_t>(n), Matrix6x::Zero(6, n));

  auto addUpper = [n](Checksum& c, const Eigen::MatrixXd& A) {
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) c.add(A(i, j));
  };
  auto addAll = [](Checksum& c, const auto& A) {
    for (Eigen::Index j = 0; j < A.cols(); ++j)
      for (Eigen::Index i = 0; i < A.rows(); ++i) c.add(A(i, j));
  };
  auto bench = [&](const std::string& key, const std::string& label, auto&& call, auto&& addResult) {
    if (!opt.wants(key)) return;
    Checksum c;
    for (int k = 0; k < count; ++k) {
      call(k);
      addResult(c);
    }
    report(key, label, timeCalls(count, opt.batches, call), c.value());
  };
  // Joint i of ours is Pinocchio joint i + 1 (joint 0 is the universe).
  auto addFk = [&](Checksum& c) {
    for (int i = 1; i <= n; ++i) {
      addAll(c, data.oMi[i].translation());
      addAll(c, data.oMi[i].rotation());
    }
  };

  bench(
      "fk", "= forwardKinematics",
      [&](int k) {
        pinocchio::forwardKinematics(model, data, qs[k]);
        doNotOptimize(data.oMi[n]);
      },
      addFk);
  bench(
      "M", "= crba LOCAL (default; fills the upper triangle only)",
      [&](int k) {
        pinocchio::crba(model, data, qs[k]);
        doNotOptimize(data.M(0, 0));
      },
      [&](Checksum& c) { addUpper(c, data.M); });
  bench(
      "M", "= crba WORLD (upper triangle only)",
      [&](int k) {
        pinocchio::crba(model, data, qs[k], pinocchio::Convention::WORLD);
        doNotOptimize(data.M(0, 0));
      },
      [&](Checksum& c) { addUpper(c, data.M); });
  bench(
      "M", "= crba LOCAL + copy upper triangle to lower (full matrix, as ours)",
      [&](int k) {
        pinocchio::crba(model, data, qs[k]);
        data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
        doNotOptimize(data.M(0, 0));
      },
      [&](Checksum& c) { addUpper(c, data.M); });
  bench(
      "gravity", "= computeGeneralizedGravity",
      [&](int k) {
        pinocchio::computeGeneralizedGravity(model, data, qs[k]);
        doNotOptimize(data.g[0]);
      },
      [&](Checksum& c) { addAll(c, data.g); });
  bench(
      "beta", "~ nonLinearEffects (g + C qd; rnea with a = 0)",
      [&](int k) {
        pinocchio::nonLinearEffects(model, data, qs[k], vs[k]);
        doNotOptimize(data.nle[0]);
      },
      [&](Checksum& c) { addAll(c, data.nle); });
  bench(
      "beta", "= computeGeneralizedGravity + computeCoriolisMatrix, g - C^T v (O(n^2))",
      [&](int k) {
        pinocchio::computeGeneralizedGravity(model, data, qs[k]);
        pinocchio::computeCoriolisMatrix(model, data, qs[k], vs[k]);
        beta.noalias() = data.g;
        beta.noalias() -= data.C.transpose() * vs[k];
        doNotOptimize(beta[0]);
      },
      [&](Checksum& c) { addAll(c, beta); });
  bench(
      "residual", "~ crba + nonLinearEffects (M upper triangle and g + C qd)",
      [&](int k) {
        pinocchio::crba(model, data, qs[k]);
        pinocchio::nonLinearEffects(model, data, qs[k], vs[k]);
        doNotOptimize(data.M(0, 0));
        doNotOptimize(data.nle[0]);
      },
      [&](Checksum& c) {
        addUpper(c, data.M);
        addAll(c, data.nle);
      });
  bench(
      "jacobians", "~ computeJointJacobians (all joints, one pass, data.J in WORLD)",
      [&](int k) {
        pinocchio::computeJointJacobians(model, data, qs[k]);
        doNotOptimize(data.J(0, 0));
      },
      [&](Checksum& c) { addAll(c, data.J); });
  bench(
      "jacobians", "= computeJointJacobians + getJointJacobian LOCAL_WORLD_ALIGNED x n",
      [&](int k) {
        pinocchio::computeJointJacobians(model, data, qs[k]);
        for (int i = 0; i < n; ++i)
          pinocchio::getJointJacobian(model, data, static_cast<pinocchio::JointIndex>(i + 1),
                                      pinocchio::LOCAL_WORLD_ALIGNED, J[static_cast<std::size_t>(i)]);
        doNotOptimize(J[static_cast<std::size_t>(n - 1)](0, 0));
      },
      [&](Checksum& c) {
        for (const Matrix6x& Ji : J) addAll(c, Ji);
      });
  bench(
      "Cqd", "= rnea(q, v, 0) with zero gravity (C qd)",
      [&](int k) {
        pinocchio::rnea(model_no_gravity, data_no_gravity, qs[k], vs[k], zero);
        doNotOptimize(data_no_gravity.tau[0]);
      },
      [&](Checksum& c) { addAll(c, data_no_gravity.tau); });
  bench(
      "CTqd", "= computeCoriolisMatrix, C^T v (O(n^2); no O(n) call)",
      [&](int k) {
        pinocchio::computeCoriolisMatrix(model, data, qs[k], vs[k]);
        tmp.noalias() = data.C.transpose() * vs[k];
        doNotOptimize(tmp[0]);
      },
      [&](Checksum& c) { addAll(c, tmp); });
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
#ifdef PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
  const char* what = "Pinocchio " PINOCCHIO_VERSION " (the pin wheel's compiled algorithms)";
#else
  const char* what = "Pinocchio " PINOCCHIO_VERSION " (algorithms instantiated from the pin wheel's headers)";
#endif
  const Options opt = bench_timing::parseOptions(argc, argv, what);
  try {
    return run(opt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
}
