#pragma once
/// \file model_error.hpp
/// The identified model's error as a per-sample torque standard deviation.
///
/// contact-identify estimates the base parameters beta (and friction, offsets)
/// with a covariance Sigma_b.  Their error d maps to a joint-torque error
/// y_b(q, qd, qdd) d, row j of the base regressor y_b,j, whose standard
/// deviation is sigma_model_j = sqrt(y_b,j Sigma_b y_b,j^T) = |L^T y_b,j^T|
/// with Sigma_b = L L^T.  The residual r sees a model torque error through
/// its own first-order dynamics (K_O, then the output low-pass): the same
/// error d, so the error in r is (filtered y_b) d, and its standard deviation
/// is |L^T (filtered y_b,j)^T|.  ModelErrorTerm filters the rows of y_b
/// exactly as the observer filters tau_ext and returns that.

#include <vector>

#include <Eigen/Core>

#include "contact/dynamics.hpp"

namespace contact {

/// What contact-identify writes (model_error.yaml, read by the daemon).
struct ModelErrorConfig {
  std::vector<int> columns;          ///< columns of jointTorqueRegressor (0 .. 10 n - 1) of the base parameters
  bool friction = false;             ///< then viscous (qd_j) and Coulomb (tanh(qd_j / v_s)) columns per joint
  bool offsets = false;              ///< then one torque-offset column (1) per joint
  double smoothing_velocity = 0.01;  ///< v_s of the Coulomb column, rad/s
  Eigen::MatrixXd factor;            ///< p x p lower-triangular L, Sigma_b = L L^T (empty: no model error term)

  bool enabled() const { return factor.size() > 0; }
  /// Columns of y_b for an n-joint chain.
  int size(int n) const { return static_cast<int>(columns.size()) + (friction ? 2 * n : 0) + (offsets ? n : 0); }
};

/// Base regressor rows (n x p), row-major so that a row is contiguous.
using MatBaseRegressor =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, kMaxJoints, kMaxRegressorColumns>;

/// Per-sample sigma_model.  Everything is sized at construction; step() and
/// instantaneous() allocate nothing.
class ModelErrorTerm {
 public:
  /// Throws std::invalid_argument when cfg does not fit the model (columns
  /// out of range, factor of the wrong size or not lower triangular).
  ModelErrorTerm(const RobotModel& model, const ModelErrorConfig& cfg);

  bool enabled() const { return enabled_; }
  /// The next step() starts afresh (residual restart).
  void reset() { initialized_ = false; }

  /// y_b (n x p) at the state in ws (velocities() done) with acceleration qdd.
  void baseRegressor(const DynamicsWorkspace& ws, const VecN& qd, const VecN& qdd, MatBaseRegressor& Yb);
  /// sigma_j = |L^T y_j^T| for every row j of Yb.
  void sigmaOfRows(const MatBaseRegressor& Yb, VecN& sigma) const;
  /// sigma_model at (q, qd, qdd) without any filtering (ws: velocities() done).
  void instantaneous(const DynamicsWorkspace& ws, const VecN& qd, const VecN& qdd, VecN& sigma);

  /// One sample of the pipeline.  qdd is estimated causally: qd low-passed
  /// with time constant accel_filter (first order, exact discretisation), then
  /// its backward difference; y_b is filtered like the residual (gain K_O per
  /// joint, then the output low-pass output_filter, 0: none), and sigma is that
  /// of the filtered rows.  dt: s since the last sample (ignored on the first).
  /// Zeros when disabled.
  void step(const DynamicsWorkspace& ws, const VecN& qd, double dt, const VecN& gain, double output_filter,
            double accel_filter, VecN& sigma);

  /// The last step's acceleration estimate, rad/s^2.
  const VecN& acceleration() const { return qdd_; }

 private:
  const RobotModel& model_;
  ModelErrorConfig cfg_;
  bool enabled_ = false;
  bool initialized_ = false;
  int n_ = 0;
  int p_ = 0;
  MatRegressor Y_;
  MatBaseRegressor Yb_, Yr_, Yf_;  // raw, through K_O, through the output filter
  VecN qd_f_, qdd_;
};

}  // namespace contact
