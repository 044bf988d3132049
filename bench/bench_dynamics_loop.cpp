// Our dynamics timed with the loop of dynamics_timing.hpp, for the side by
// side comparison with bench/pinocchio/bench_pinocchio (same states file,
// same loop, same statistics); bench/run_dynamics_bench.sh runs both and
// prints the ratios.  Every quantity includes forward kinematics, as each
// Pinocchio algorithm it is compared with does its own.
//
// This file has its own main(): the bench/ glob links benchmark_main, a
// static archive whose main is then not pulled in.
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "contact/dynamics.hpp"
#include "contact/robot_model.hpp"
#include "dynamics_timing.hpp"

namespace contact {
namespace {

using bench_timing::Checksum;
using bench_timing::doNotOptimize;
using bench_timing::Options;
using bench_timing::report;
using bench_timing::timeCalls;

int run(const Options& opt) {
  const RobotModel model = loadUrdf(opt.urdf_path);
  const bench_timing::States states = bench_timing::readStates(opt.states_path);
  const int n = model.n();
  if (states.n != n) {
    std::fprintf(stderr, "%s: states have %d joints, model %d\n", opt.states_path.c_str(), states.n, n);
    return 1;
  }
  const int count = states.size();
  std::vector<VecN> qs(static_cast<std::size_t>(count)), qds(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    qs[k] = Eigen::Map<const Eigen::VectorXd>(states.q[k].data(), n);
    qds[k] = Eigen::Map<const Eigen::VectorXd>(states.qdot[k].data(), n);
  }
  DynamicsWorkspace ws(model);
  const FrictionConfig no_friction;
  MatN M(n, n);
  VecN g(n), beta(n), Cqd(n), CTqd(n);
  Mat6N J[kMaxJoints];
  for (Mat6N& Ji : J) Ji.setZero(6, n);

  auto addUpper = [n](Checksum& c, const MatN& A) {
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) c.add(A(i, j));
  };
  auto addAll = [](Checksum& c, const auto& A) {
    for (Eigen::Index j = 0; j < A.cols(); ++j)
      for (Eigen::Index i = 0; i < A.rows(); ++i) c.add(A(i, j));
  };
  // Check pass (untimed) then timing, per quantity.
  auto bench = [&](const std::string& key, const std::string& label, auto&& call, auto&& addResult) {
    if (!opt.wants(key)) return;
    Checksum c;
    for (int k = 0; k < count; ++k) {
      call(k);
      addResult(c);
    }
    report(key, label, timeCalls(count, opt.batches, call), c.value());
  };

  bench(
      "fk", "= forwardKinematics",
      [&](int k) {
        forwardKinematics(model, qs[k], ws);
        doNotOptimize(ws.T_B_L[n - 1].p);
      },
      [&](Checksum& c) {
        for (int i = 0; i < n; ++i) {
          addAll(c, ws.T_B_L[i].p);
          addAll(c, ws.T_B_L[i].R);
        }
      });
  bench(
      "M", "= forwardKinematics + inertiaMatrix (fills both triangles)",
      [&](int k) {
        forwardKinematics(model, qs[k], ws);
        inertiaMatrix(model, ws, M);
        doNotOptimize(M);
      },
      [&](Checksum& c) { addUpper(c, M); });
  bench(
      "gravity", "= forwardKinematics + gravityTorque",
      [&](int k) {
        forwardKinematics(model, qs[k], ws);
        gravityTorque(model, ws, g);
        doNotOptimize(g);
      },
      [&](Checksum& c) { addAll(c, g); });
  bench(
      "beta", "= forwardKinematics + velocities + gravityTorque + coriolisTransposeTorque (g - C^T qd)",
      [&](int k) {
        forwardKinematics(model, qs[k], ws);
        velocities(model, qds[k], ws);
        gravityTorque(model, ws, g);
        coriolisTransposeTorque(model, ws, CTqd);
        beta = g - CTqd;
        doNotOptimize(beta);
      },
      [&](Checksum& c) { addAll(c, beta); });
  bench(
      "residual", "= residualTerms (M and beta, one pass, no friction)",
      [&](int k) {
        residualTerms(model, no_friction, qs[k], qds[k], ws, M, beta);
        doNotOptimize(M);
        doNotOptimize(beta);
      },
      [&](Checksum& c) {
        addUpper(c, M);
        addAll(c, beta);
      });
  bench(
      "jacobians", "= forwardKinematics + linkJacobian x n (6 x n each, linear rows first)",
      [&](int k) {
        forwardKinematics(model, qs[k], ws);
        for (int i = 0; i < n; ++i) linkJacobian(model, ws, i, J[i]);
        doNotOptimize(J[n - 1]);
      },
      [&](Checksum& c) {
        for (int i = 0; i < n; ++i) addAll(c, J[i]);
      });
  bench(
      "Cqd", "= forwardKinematics + velocities + coriolisTorque (C qd)",
      [&](int k) {
        forwardKinematics(model, qs[k], ws);
        velocities(model, qds[k], ws);
        coriolisTorque(model, ws, Cqd);
        doNotOptimize(Cqd);
      },
      [&](Checksum& c) { addAll(c, Cqd); });
  bench(
      "CTqd", "= forwardKinematics + velocities + coriolisTransposeTorque (C^T qd)",
      [&](int k) {
        forwardKinematics(model, qs[k], ws);
        velocities(model, qds[k], ws);
        coriolisTransposeTorque(model, ws, CTqd);
        doNotOptimize(CTqd);
      },
      [&](Checksum& c) { addAll(c, CTqd); });
  return 0;
}

}  // namespace
}  // namespace contact

int main(int argc, char** argv) {
  const bench_timing::Options opt =
      bench_timing::parseOptions(argc, argv, "the contact library's dynamics (core/src/dynamics.cpp)");
  try {
    return contact::run(opt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
}
