// Test helper: the core's joint-torque regressor and model-error term at
// states read from stdin, for the cross-checks against Pinocchio and
// contact-identify (tests/python/test_regressor.py).
//   regressor_probe URDF [MODEL_ERROR_YAML] < states.txt > out.txt
// Input: one state a line, q, qdot, qddot (n values each).
// Output per state, one line: Y (n x 10 n, row-major), then, with a
// model_error.yaml, sigma_model (n values, unfiltered), 17 significant digits.
#include <cstdio>
#include <iostream>
#include <sstream>

#include "contact/dynamics.hpp"
#include "contact/model_error.hpp"
#include "contactd/config.hpp"

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: regressor_probe URDF [MODEL_ERROR_YAML] < states\n");
    return 2;
  }
  try {
    const contact::RobotModel model = contact::loadUrdf(argv[1]);
    contact::ModelErrorConfig me;
    if (argc == 3) me = contactd::readModelError(argv[2], model);
    contact::ModelErrorTerm term(model, me);
    contact::DynamicsWorkspace ws(model);
    const int n = model.n();
    std::string line;
    while (std::getline(std::cin, line)) {
      std::istringstream in(line);
      contact::VecN q(n), qd(n), qdd(n);
      for (int i = 0; i < n; ++i) in >> q[i];
      for (int i = 0; i < n; ++i) in >> qd[i];
      for (int i = 0; i < n; ++i) in >> qdd[i];
      if (!in) continue;
      contact::forwardKinematics(model, q, ws);
      contact::velocities(model, qd, ws);
      contact::MatRegressor Y;
      contact::jointTorqueRegressor(model, ws, qdd, Y);
      for (int r = 0; r < Y.rows(); ++r)
        for (int c = 0; c < Y.cols(); ++c) std::printf("%.17g ", Y(r, c));
      if (term.enabled()) {
        contact::VecN sigma;
        term.instantaneous(ws, qd, qdd, sigma);
        for (int j = 0; j < n; ++j) std::printf("%.17g ", sigma[j]);
      }
      std::printf("\n");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regressor_probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
