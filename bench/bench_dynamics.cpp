// Time per call of the dynamics of the 7-joint LWR4+ model, over a fixed set
// of 1000 random states (seeded: q uniform within the joint limits, qdot
// uniform in [-2, 2] rad/s), one state per iteration, cycling.  Every
// quantity includes the forward kinematics it needs, as it does in the loop.
// Google Benchmark reports time per iteration = ns per call.
//
// For the comparison with Pinocchio on the same states and with the same
// loop, use bench/run_dynamics_bench.sh (bench_dynamics_loop and
// bench/pinocchio/).
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "contact/dynamics.hpp"
#include "contact/robot_model.hpp"

namespace contact {
namespace {

constexpr int kStates = 1000;

struct Fixture {
  RobotModel model = loadUrdf(std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/lwr4plus.urdf");
  std::vector<VecN> q, qdot;
  Fixture() {
    const int n = model.n();
    std::mt19937_64 rng(20261213);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    for (int k = 0; k < kStates; ++k) {
      VecN qk(n), qdk(n);
      for (int i = 0; i < n; ++i) {
        const Link& b = model.links[i];
        qk[i] = b.lower + (b.upper - b.lower) * U(rng);
      }
      for (int i = 0; i < n; ++i) qdk[i] = -2.0 + 4.0 * U(rng);
      q.push_back(qk);
      qdot.push_back(qdk);
    }
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

void forwardKinematicsOnly(benchmark::State& state) {
  const Fixture& f = fixture();
  DynamicsWorkspace ws(f.model);
  int k = 0;
  for (auto _ : state) {
    forwardKinematics(f.model, f.q[k], ws);
    benchmark::DoNotOptimize(ws.T_B_L[ws.n - 1]);
    benchmark::ClobberMemory();
    k = (k + 1) % kStates;
  }
}
BENCHMARK(forwardKinematicsOnly)->Name("FK");  // forwardKinematics alone

void inertia(benchmark::State& state) {
  const Fixture& f = fixture();
  DynamicsWorkspace ws(f.model);
  MatN M(ws.n, ws.n);
  int k = 0;
  for (auto _ : state) {
    forwardKinematics(f.model, f.q[k], ws);
    inertiaMatrix(f.model, ws, M);
    benchmark::DoNotOptimize(M);
    benchmark::ClobberMemory();
    k = (k + 1) % kStates;
  }
}
BENCHMARK(inertia)->Name("M");  // FK + inertiaMatrix

void beta(benchmark::State& state) {
  const Fixture& f = fixture();
  DynamicsWorkspace ws(f.model);
  VecN g(ws.n), CTqd(ws.n), b(ws.n);
  int k = 0;
  for (auto _ : state) {
    forwardKinematics(f.model, f.q[k], ws);
    velocities(f.model, f.qdot[k], ws);
    gravityTorque(f.model, ws, g);
    coriolisTransposeTorque(f.model, ws, CTqd);
    b = g - CTqd;
    benchmark::DoNotOptimize(b);
    benchmark::ClobberMemory();
    k = (k + 1) % kStates;
  }
}
BENCHMARK(beta)->Name("beta");  // g - C^T qd: FK + velocities + gravityTorque + coriolisTransposeTorque

void residual(benchmark::State& state) {
  const Fixture& f = fixture();
  DynamicsWorkspace ws(f.model);
  const FrictionConfig no_friction;
  MatN M(ws.n, ws.n);
  VecN b(ws.n);
  int k = 0;
  for (auto _ : state) {
    residualTerms(f.model, no_friction, f.q[k], f.qdot[k], ws, M, b);
    benchmark::DoNotOptimize(M);
    benchmark::DoNotOptimize(b);
    benchmark::ClobberMemory();
    k = (k + 1) % kStates;
  }
}
BENCHMARK(residual)->Name("residualTerms");  // M and beta in one pass

void jacobians(benchmark::State& state) {
  const Fixture& f = fixture();
  DynamicsWorkspace ws(f.model);
  Mat6N J[kMaxJoints];
  for (Mat6N& Ji : J) Ji.setZero(6, ws.n);
  int k = 0;
  for (auto _ : state) {
    forwardKinematics(f.model, f.q[k], ws);
    for (int i = 0; i < ws.n; ++i) linkJacobian(f.model, ws, i, J[i]);
    benchmark::DoNotOptimize(J);
    benchmark::ClobberMemory();
    k = (k + 1) % kStates;
  }
}
BENCHMARK(jacobians)->Name("linkJacobians");  // FK + linkJacobian for each of the 7 links

void coriolis(benchmark::State& state) {
  const Fixture& f = fixture();
  DynamicsWorkspace ws(f.model);
  VecN Cqd(ws.n);
  int k = 0;
  for (auto _ : state) {
    forwardKinematics(f.model, f.q[k], ws);
    velocities(f.model, f.qdot[k], ws);
    coriolisTorque(f.model, ws, Cqd);
    benchmark::DoNotOptimize(Cqd);
    benchmark::ClobberMemory();
    k = (k + 1) % kStates;
  }
}
BENCHMARK(coriolis)->Name("Cqd");  // FK + velocities + coriolisTorque

}  // namespace
}  // namespace contact
