// Test helper: evaluates the core dynamics at states read from stdin, for the
// cross-check against Pinocchio (tests/python/test_dynamics_pinocchio.py).
//   dynamics_probe URDF < states.txt > out.txt
// Input: one state a line, q (n values) then qdot (n values).
// Output per state, one line: M (row-major), g, C qdot, C^T qdot, then the 6 x n
// Jacobian of each link origin (row-major), all with 17 significant digits.
#include <cstdio>
#include <iostream>
#include <sstream>

#include "contact/dynamics.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: dynamics_probe URDF < states\n");
    return 2;
  }
  try {
    const contact::RobotModel model = contact::loadUrdf(argv[1]);
    contact::DynamicsWorkspace ws(model);
    const int n = model.n();
    std::string line;
    while (std::getline(std::cin, line)) {
      std::istringstream in(line);
      contact::VecN q(n), qd(n);
      for (int i = 0; i < n; ++i) in >> q[i];
      for (int i = 0; i < n; ++i) in >> qd[i];
      if (!in) continue;
      contact::forwardKinematics(model, q, ws);
      contact::velocities(model, qd, ws);
      contact::MatN M;
      contact::VecN g, Cqd, CTqd;
      contact::inertiaMatrix(model, ws, M);
      contact::gravityTorque(model, ws, g);
      contact::coriolisTorque(model, ws, Cqd);
      contact::coriolisTransposeTorque(model, ws, CTqd);
      auto put = [](double x) { std::printf("%.17g ", x); };
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) put(M(r, c));
      for (int i = 0; i < n; ++i) put(g[i]);
      for (int i = 0; i < n; ++i) put(Cqd[i]);
      for (int i = 0; i < n; ++i) put(CTqd[i]);
      for (int b = 0; b < n; ++b) {
        contact::Mat6N J;
        contact::linkJacobian(model, ws, b, J);
        for (int r = 0; r < 6; ++r)
          for (int c = 0; c < n; ++c) put(J(r, c));
      }
      std::printf("\n");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dynamics_probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
