#include "contact/model_error.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace contact {

ModelErrorTerm::ModelErrorTerm(const RobotModel& model, const ModelErrorConfig& cfg)
    : model_(model), cfg_(cfg), n_(model.n()) {
  qd_f_.setZero(n_);
  qdd_.setZero(n_);
  enabled_ = cfg.enabled();
  if (!enabled_) return;
  p_ = cfg.size(n_);
  const int full = kLinkParameters * n_;
  for (const int c : cfg.columns)
    if (c < 0 || c >= full)
      throw std::invalid_argument("columns: " + std::to_string(c) + " is not a regressor column (0.." +
                                  std::to_string(full - 1) + ")");
  if (p_ > kMaxRegressorColumns)
    throw std::invalid_argument("columns: " + std::to_string(p_) + " parameters, at most " +
                                std::to_string(kMaxRegressorColumns));
  if (cfg.factor.rows() != p_ || cfg.factor.cols() != p_)
    throw std::invalid_argument("cholesky: must be " + std::to_string(p_) + " x " + std::to_string(p_) +
                                " (the parameters), got " + std::to_string(cfg.factor.rows()) + " x " +
                                std::to_string(cfg.factor.cols()));
  for (int r = 0; r < p_; ++r)
    for (int c = r + 1; c < p_; ++c)
      if (cfg.factor(r, c) != 0.0) throw std::invalid_argument("cholesky: must be lower triangular");
  if (!cfg.factor.allFinite()) throw std::invalid_argument("cholesky: values must be finite");
  if (!(cfg.smoothing_velocity > 0.0)) throw std::invalid_argument("smoothing_velocity: must be > 0");
  Y_.setZero(n_, full);
  Yb_.setZero(n_, p_);
  Yr_.setZero(n_, p_);
  Yf_.setZero(n_, p_);
}

void ModelErrorTerm::baseRegressor(const DynamicsWorkspace& ws, const VecN& qd, const VecN& qdd, MatBaseRegressor& Yb) {
  jointTorqueRegressor(model_, ws, qdd, Y_);
  Yb.setZero(n_, p_);
  const int nb = static_cast<int>(cfg_.columns.size());
  for (int k = 0; k < nb; ++k) Yb.col(k) = Y_.col(cfg_.columns[k]);
  int c = nb;
  if (cfg_.friction) {
    for (int j = 0; j < n_; ++j) Yb(j, c + j) = qd[j];
    c += n_;
    for (int j = 0; j < n_; ++j) Yb(j, c + j) = std::tanh(qd[j] / cfg_.smoothing_velocity);
    c += n_;
  }
  if (cfg_.offsets)
    for (int j = 0; j < n_; ++j) Yb(j, c + j) = 1.0;
}

void ModelErrorTerm::sigmaOfRows(const MatBaseRegressor& Yb, VecN& sigma) const {
  sigma.setZero(n_);
  const Eigen::MatrixXd& L = cfg_.factor;
  for (int j = 0; j < n_; ++j) {
    double s2 = 0.0;
    for (int c = 0; c < p_; ++c) {
      // (L^T y)_c = sum_{r >= c} L(r, c) y_r: L is lower triangular.
      const double z = Yb.row(j).segment(c, p_ - c).dot(L.col(c).segment(c, p_ - c));
      s2 += z * z;
    }
    sigma[j] = std::sqrt(s2);
  }
}

void ModelErrorTerm::instantaneous(const DynamicsWorkspace& ws, const VecN& qd, const VecN& qdd, VecN& sigma) {
  if (!enabled_) {
    sigma.setZero(n_);
    return;
  }
  baseRegressor(ws, qd, qdd, Yb_);
  sigmaOfRows(Yb_, sigma);
}

void ModelErrorTerm::step(const DynamicsWorkspace& ws, const VecN& qd, double dt, const VecN& gain,
                          double output_filter, double accel_filter, VecN& sigma) {
  if (!enabled_) {
    sigma.setZero(n_);
    return;
  }
  if (!initialized_ || !(dt > 0.0)) {
    if (!initialized_) {
      // The residual restarts at 0: so does the error it has seen.
      qd_f_ = qd;
      qdd_.setZero(n_);
      Yr_.setZero();
      Yf_.setZero();
      initialized_ = true;
    }
    sigmaOfRows(Yf_, sigma);
    return;
  }
  const double c = accel_filter > 0.0 ? std::exp(-dt / accel_filter) : 0.0;
  for (int j = 0; j < n_; ++j) {
    const double prev = qd_f_[j];
    qd_f_[j] = c * prev + (1.0 - c) * qd[j];
    qdd_[j] = (qd_f_[j] - prev) / dt;
  }
  baseRegressor(ws, qd, qdd_, Yb_);
  const double b = output_filter > 0.0 ? std::exp(-dt / output_filter) : 0.0;
  for (int j = 0; j < n_; ++j) {
    const double a = std::exp(-gain[j] * dt);
    Yr_.row(j) = a * Yr_.row(j) + (1.0 - a) * Yb_.row(j);
  }
  Yf_ = b * Yf_ + (1.0 - b) * Yr_;
  sigmaOfRows(Yf_, sigma);
}

}  // namespace contact
