// The evidence window on its own: the constrained force fit, the window's
// sums, the steadiness test and the Laplace extent, on exact torques J^T f.
#include "contact/evidence_window.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "contact/mesh_surface.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

/// The definition snapshotStats computes by prefix sums: the sums over the
/// joints j <= b of each row's B and d, term by term.
void snapshotStatsBySums(const Snapshot& snap, int num_joints, LinkStats* stats, ForceFrame frame, double scale) {
  double s = 0.0;
  for (int j = 0; j < num_joints; ++j) s += (snap.r[j] * snap.inv_sigma[j]) * (snap.r[j] * snap.inv_sigma[j]);
  for (int b = 0; b < num_joints; ++b) {
    LinkStats& st = stats[b];
    st.setZero();
    st.s = s;
    for (int j = 0; j <= b; ++j) {
      const double sj = snap.inv_sigma[j];
      const double y = snap.r[j] * sj;
      Mat3 B = (scale * sj) * skew(snap.z[j]) * snap.R[b];
      Vec3 d = (scale * sj) * snap.z[j].cross(snap.o[b] - snap.o[j]);
      if (frame == ForceFrame::kLink) {
        B = snap.R[b].transpose() * B;
        d = snap.R[b].transpose() * d;
      }
      for (int a = 0; a < 3; ++a) {
        for (int c = 0; c < 3; ++c) st.T[a][c] += B.col(a) * B.col(c).transpose();
        st.U[a] += B.col(a) * d.transpose() + d * B.col(a).transpose();
      }
      st.V += d * d.transpose();
      st.C += y * B;
      st.c0 += y * d;
    }
  }
}

class EvidenceWindowTest : public ::testing::Test {
 protected:
  EvidenceWindowTest() : model_(loadUrdf(testing::kLwrUrdf)), surfaces_(model_), ws_(model_) {
    VecN q(7);
    q << 0.1, 0.2, 0.0, 1.6, 0.1, 0.1, 0.8;
    forwardKinematics(model_, q, ws_);
    surfaces_.closestTouchablePoint(kLink, Vec3(-0.043, -0.0495, -0.023), &sp_);
    n_B_ = ws_.T_B_L[kLink].R * sp_.normal;
    sigma_ = VecN::Constant(7, 0.1);
  }
  /// A snapshot at the fixture's pose with the exact residual of the force
  /// (3, -12, 7) N at the surface point and sigma 0.07 N m.
  Snapshot poseSnapshot() const {
    Snapshot snap;
    for (int b = 0; b < 7; ++b) {
      snap.R[b] = ws_.T_B_L[b].R;
      snap.o[b] = ws_.T_B_L[b].p;
      snap.z[b] = ws_.z_B[b];
    }
    snap.r = residual(Vec3(3.0, -12.0, 7.0));
    snap.inv_sigma = VecN::Constant(7, 1.0 / 0.07);
    return snap;
  }
  /// f(stats, b) for poseSnapshot's statistics of every link b, in both
  /// frames, unscaled and scaled by 0.37.
  template <typename F>
  void forEachLinkStats(const F& f) const {
    const Snapshot snap = poseSnapshot();
    for (ForceFrame frame : {ForceFrame::kBase, ForceFrame::kLink}) {
      for (double scale : {1.0, 0.37}) {
        LinkStats st[7];
        snapshotStats(snap, 7, st, frame, scale);
        for (int b = 0; b < 7; ++b) f(st[b], b);
      }
    }
  }
  /// Exact residual of force f at the surface point.
  VecN residual(const Vec3& f) const {
    Mat3N J;
    pointJacobian(model_, ws_, kLink, ws_.T_B_L[kLink] * sp_.point, J);
    return J.transpose() * f;
  }
  /// Sample k of a contact at the surface point (utime t0 + k ms): pushed,
  /// and at every 8th the window's reference set to the point and its fit
  /// there (the filter's iteration end).
  void pushAtPoint(EvidenceWindow& w, std::int64_t t0, int k, const VecN& r, const VecN& sigma) const {
    w.push(ws_, t0 + 1000 * k, r, sigma);
    if (k % 8 == 0) {
      Vec3 f;
      w.evaluate(kLink, sp_.point, sp_.normal, &f);
      w.setReference(kLink, sp_.point, sp_.normal, f, true);
    }
  }
  static EvidenceOptions currentOnly() {
    EvidenceOptions o;
    o.window = 0.0;
    o.force_prior = 0.0;
    o.push_only = false;
    return o;
  }
  /// A 6 s window with the shipped force models (magnitude per snapshot,
  /// base or link frame).
  static EvidenceOptions sixSecondModels() {
    EvidenceOptions o = currentOnly();
    o.window = 6.0;
    o.window_samples = 60;
    o.force_scale = true;
    o.force_frame = ForceFrame::kAuto;
    return o;
  }
  /// Seeded noise, about N(0, 1) (the sum of 12 uniforms less 6), so that
  /// misfits are chi-square like.
  struct Noise {
    explicit Noise(std::uint64_t seed) : lcg(seed) {}
    testing::Lcg lcg;
    double operator()() {
      double s = 0.0;
      for (int i = 0; i < 12; ++i) s += lcg.unit();
      return s - 6.0;
    }
  };

  static constexpr int kLink = 5;
  RobotModel model_;
  LinkSurfaces surfaces_;
  DynamicsWorkspace ws_;
  SurfacePoint sp_;
  Vec3 n_B_;
  VecN sigma_;
};

TEST_F(EvidenceWindowTest, FitsTheForceAtTheTruePoint) {
  EvidenceWindow w(7, currentOnly());
  const Vec3 f = -20.0 * n_B_ + Vec3(2.0, -1.0, 0.5);
  w.push(ws_, 1000, residual(f), sigma_);
  Vec3 fit;
  // Zero to the rounding of H = s - 2 c.f + f.A f, s = |r / sigma|^2 ~ 1e4 here.
  EXPECT_LT(w.evaluate(kLink, sp_.point, sp_.normal, &fit), 1e-10);
  EXPECT_LT((fit - f).norm(), 1e-6 * f.norm());
  // 3 cm along the surface the torques are not explained.
  const Vec3 off = sp_.point + 0.03 * sp_.normal.unitOrthogonal();
  EXPECT_GT(w.evaluate(kLink, off, sp_.normal, &fit), 1.0);
}

TEST_F(EvidenceWindowTest, PushOnlyKeepsTheForceOutOfThePull) {
  const VecN r = residual(15.0 * n_B_);  // a pull: not a contact force
  EvidenceOptions o = currentOnly();
  EvidenceWindow free(7, o);
  o.push_only = true;
  EvidenceWindow push(7, o);
  o.push_only = false;
  o.friction_coefficient = 0.5;
  EvidenceWindow cone(7, o);
  Vec3 f;
  for (EvidenceWindow* w : {&free, &push, &cone}) w->push(ws_, 1000, r, sigma_);
  EXPECT_LT(free.evaluate(kLink, sp_.point, sp_.normal, &f), 1e-10);  // zero to H's rounding
  EXPECT_NEAR(f.dot(n_B_), 15.0, 1e-6);
  EXPECT_GT(push.evaluate(kLink, sp_.point, sp_.normal, &f), 1.0);
  EXPECT_LE(f.dot(n_B_), 1e-9);
  EXPECT_GT(cone.evaluate(kLink, sp_.point, sp_.normal, &f), 1.0);
  const double fn = -f.dot(n_B_);
  EXPECT_LE((f + fn * n_B_).norm(), 0.5 * fn + 1e-9);
}

TEST_F(EvidenceWindowTest, TheWindowSumsSteadySnapshots) {
  EvidenceOptions o = currentOnly();
  EvidenceWindow single(7, o);
  o.window = 1.0;
  o.window_samples = 10;  // one snapshot per 0.1 s
  EvidenceWindow window(7, o);
  const VecN r = residual(-20.0 * n_B_);
  for (int k = 0; k <= 500; ++k) window.push(ws_, 1000 + 1000 * k, r, sigma_);
  single.push(ws_, 1000, r, sigma_);
  // Steady from 50 ms on, then one snapshot per 100 ms: 50, 150, ..., 450.
  EXPECT_EQ(window.snapshots(), 5);
  // Constant data and no prior: the same force fit, the cost once per term.
  const Vec3 off = sp_.point + 0.02 * sp_.normal.unitOrthogonal();
  Vec3 f1, fw;
  const double h1 = single.evaluate(kLink, off, sp_.normal, &f1);
  const double hw = window.evaluate(kLink, off, sp_.normal, &fw);
  const int terms = window.snapshots() + (window.liveInWindow() ? 0 : 1);
  EXPECT_NEAR(hw, terms * h1, 1e-9 * hw);
  EXPECT_LT((fw - f1).norm(), 1e-9 * f1.norm());
}

TEST_F(EvidenceWindowTest, ARampIsLeftOut) {
  EvidenceOptions o = currentOnly();
  o.window = 1.0;
  o.window_samples = 10;
  EvidenceWindow w(7, o);
  const VecN r = residual(-20.0 * n_B_);
  // Growing 10 x per second: 5 % in 50 ms only after 1 s.
  for (int k = 1; k <= 500; ++k) w.push(ws_, 1000 * k, (k * 1e-3 / 0.1) * r, sigma_);
  EXPECT_EQ(w.snapshots(), 0);
  EXPECT_FALSE(w.liveInWindow());
  w.reset();
  EXPECT_EQ(w.snapshots(), 0);
}

TEST_F(EvidenceWindowTest, LaplaceSpreadIsBoundedByTheCap) {
  EvidenceOptions o = currentOnly();
  o.max_spread = 0.15;
  EvidenceWindow w(7, o);
  w.push(ws_, 1000, residual(-20.0 * n_B_), sigma_);
  const double s = w.laplaceSpread(kLink, sp_.point, sp_.normal);
  EXPECT_GT(s, 0.0);
  EXPECT_LT(s, 0.01);  // 20 N on the wrist at 0.1 N m noise: a few mm
  EvidenceWindow none(7, o);
  none.push(ws_, 1000, VecN::Zero(7), VecN::Constant(7, 1e3));  // no information
  EXPECT_NEAR(none.laplaceSpread(kLink, sp_.point, sp_.normal), o.max_spread, 1e-12);
}

TEST_F(EvidenceWindowTest, SnapshotsLeaveTheWindowWithAge) {
  EvidenceOptions o = currentOnly();
  o.window = 1.0;
  o.window_samples = 10;
  EvidenceWindow w(7, o);
  const VecN r = residual(-20.0 * n_B_);
  for (int k = 0; k <= 500; ++k) w.push(ws_, 1000 + 1000 * k, r, sigma_);
  EXPECT_EQ(w.snapshots(), 5);  // 50, 150, ..., 450 ms
  // No new snapshot (doubling every 50 ms: never steady), but time goes on:
  // at 1.3 s only the snapshots of the last second remain (350, 450 ms).
  for (int k = 501; k <= 1300; ++k) w.push(ws_, 1000 + 1000 * k, std::exp2((k - 500) / 50.0) * r, sigma_);
  EXPECT_EQ(w.snapshots(), 2);
}

// A force of 10-40 N at 1 Hz at the surface point for 2 s at 1 kHz, the
// reference set at the true point every 8 samples (as the filter does after
// every iteration).
TEST_F(EvidenceWindowTest, ForceScaleSharesTheDirectionNotTheMagnitude) {
  EvidenceOptions o = currentOnly();
  o.window = 2.0;
  o.window_samples = 40;
  o.steady_interval = 0.05;
  o.steady_tolerance = 0.05;
  EvidenceWindow fixed(7, o);
  o.force_scale = true;
  EvidenceWindow scaled(7, o);
  const Vec3 dir = (-n_B_ + 0.2 * n_B_.unitOrthogonal()).normalized();
  for (int k = 0; k < 2000; ++k) {
    const double mag = 25.0 + 15.0 * std::sin(2.0 * M_PI * 1.0 * k * 1e-3);  // 10-40 N at 1 Hz
    const VecN r = residual(mag * dir);
    for (EvidenceWindow* w : {&fixed, &scaled}) {
      w->push(ws_, 1000 + 1000 * k, r, sigma_);
      if (k % 8 == 0) w->setReference(kLink, sp_.point, sp_.normal, 20.0 * dir, true);
    }
  }
  const double mag = 25.0 + 15.0 * std::sin(2.0 * M_PI * 1.0 * 1999 * 1e-3);
  // Steady in direction throughout: the scaled window takes a snapshot
  // every 50 ms, the fixed one only near the extremes.
  EXPECT_GE(scaled.snapshots(), 35);
  EXPECT_LT(fixed.snapshots(), scaled.snapshots());
  Vec3 fs, ff;
  const double hs = scaled.evaluate(kLink, sp_.point, sp_.normal, &fs);
  const double hf = fixed.evaluate(kLink, sp_.point, sp_.normal, &ff);
  EXPECT_TRUE(scaled.scaled());  // the per-snapshot magnitude explains it far better
  EXPECT_LT(hs, 1e-6);           // exact torques: explained at the true point
  EXPECT_GT(hf, 100.0);          // one force for 10 and 40 N: not
  // The published force: the live sample's magnitude along the window's direction.
  const Vec3 live = scaled.liveForce(kLink, sp_.point, fs);
  EXPECT_LT((live - mag * dir).norm(), 1e-6 * mag);
  // 2 cm off the point the scaled window still tells the points apart.
  const Vec3 off = sp_.point + 0.02 * sp_.normal.unitOrthogonal();
  EXPECT_GT(scaled.evaluate(kLink, off, sp_.normal, &fs), 1.0);
}

TEST_F(EvidenceWindowTest, TheLeadMakesUpTheResidualsLagBehindAChangingForce) {
  // The residual trails the force by its ramp lag L (residualRampLag): fed
  // r(t) = J^T f(t - L), the lead publishes f(t) exactly for a ramp, and
  // nearly so for the varying-force family's 1 Hz sine; without it, f(t - L).
  EvidenceOptions o = currentOnly();
  o.window = 2.0;
  o.window_samples = 40;
  o.force_scale = true;
  EvidenceWindow none(7, o);
  o.lead_window = 0.03;
  EvidenceWindow lead(7, o);
  const double L = 0.0145;
  const VecN lag = VecN::Constant(7, L);
  const Vec3 dir = (-n_B_ + 0.2 * n_B_.unitOrthogonal()).normalized();
  auto run = [&](const auto& mag, int samples, double* lead_err, double* none_err) {
    for (EvidenceWindow* w : {&none, &lead}) w->reset();
    for (int k = 0; k < samples; ++k) {
      const VecN r = residual(mag(k * 1e-3 - L) * dir);
      for (EvidenceWindow* w : {&none, &lead}) {
        w->push(ws_, 1000 * k, r, sigma_, &lag);
        if (k % 8 == 0) w->setReference(kLink, sp_.point, sp_.normal, 20.0 * dir, true);
      }
      // Fewer than kLeadMin residuals since reset: no slope, no lead.
      if (k < EvidenceWindow::kLeadMin - 1) {
        EXPECT_EQ(lead.leadResidual(), r) << k;
      }
    }
    ASSERT_TRUE(lead.scaled());
    const Vec3 truth = mag((samples - 1) * 1e-3) * dir;
    *lead_err = (lead.liveForce(kLink, sp_.point, 20.0 * dir) - truth).norm();
    *none_err = (none.liveForce(kLink, sp_.point, 20.0 * dir) - truth).norm();
  };
  double lead_err = 0.0, none_err = 0.0;
  run([](double t) { return 10.0 + 20.0 * t; }, 2000, &lead_err, &none_err);  // 10-50 N over 2 s
  EXPECT_NEAR(none_err, 20.0 * L, 1e-6);                                      // f(t - L)
  EXPECT_LT(lead_err, 1e-9);
  run([](double t) { return 25.0 + 15.0 * std::sin(2.0 * M_PI * t); }, 2001, &lead_err, &none_err);
  EXPECT_GT(none_err, 1.3);  // 15 N x 2 pi x L at the steepest point (t = 2 s)
  // The slope is the 30 ms line's, about the sine's 15 ms + L earlier
  // (cos(2 pi 0.03) = 0.983 of the steepest): under 3 % of the lag is left.
  EXPECT_LT(lead_err, 0.03 * none_err);
  // A still force: nothing to make up.
  lead.reset();
  const VecN r = residual(25.0 * dir);
  for (int k = 0; k < 100; ++k) lead.push(ws_, 1000 * k, r, sigma_, &lag);
  EXPECT_LT((lead.leadResidual() - r).norm(), 1e-12 * r.norm());
  // No lag given: no lead.
  lead.reset();
  for (int k = 0; k < 50; ++k) lead.push(ws_, 1000 * k, (1.0 + 0.01 * k) * r, sigma_);
  EXPECT_EQ(lead.leadResidual(), (1.0 + 0.01 * 49) * r);  // the last residual as it is
}

TEST_F(EvidenceWindowTest, RemeasuringPutsTheMagnitudesOfARuledOutReferenceInOneUnit) {
  // A 10-40 N push at the fixture's point on link 5, its snapshots measured
  // against references the filter later rules out (a point on link 3, then a
  // wrong direction on link 5): measured again against the true reference,
  // the window is the one that had the true reference throughout.
  EvidenceOptions o = currentOnly();
  o.window = 2.0;
  o.window_samples = 40;
  o.force_scale = true;
  o.force_frame = ForceFrame::kAuto;
  EvidenceWindow wrong(7, o), right(7, o);
  SurfacePoint p3;
  ASSERT_TRUE(surfaces_.closestTouchablePoint(3, Vec3(0.05, 0.0, 0.1), &p3));
  const Vec3 dir = (-n_B_ + 0.2 * n_B_.unitOrthogonal()).normalized();
  const Vec3 other = (-n_B_ + 0.8 * n_B_.unitOrthogonal()).normalized();
  const Vec3 n3_B = ws_.T_B_L[3].R * p3.normal;
  for (int k = 0; k < 1500; ++k) {
    const double mag = 25.0 + 15.0 * std::sin(2.0 * M_PI * k * 1e-3);
    const VecN r = residual(mag * dir);
    wrong.push(ws_, 1000 + 1000 * k, r, sigma_);
    right.push(ws_, 1000 + 1000 * k, r, sigma_);
    if (k % 8 == 0) {
      if (k < 700)
        wrong.setReference(3, p3.point, p3.normal, -20.0 * n3_B, false);
      else
        wrong.setReference(kLink, sp_.point, sp_.normal, 20.0 * other, false);
      right.setReference(kLink, sp_.point, sp_.normal, 20.0 * dir, false);
    }
  }
  ASSERT_GE(wrong.snapshots(), 20);
  ASSERT_EQ(wrong.snapshots(), right.snapshots());
  wrong.setReference(kLink, sp_.point, sp_.normal, 20.0 * dir, false);
  Vec3 f_wrong, f_right;
  const double h_right = right.evaluateIn(ForceFrame::kBase, true, kLink, sp_.point, sp_.normal, &f_right);
  const double h_before = wrong.evaluateIn(ForceFrame::kBase, true, kLink, sp_.point, sp_.normal, &f_wrong);
  EXPECT_LT(h_right, 1e-6);   // exact torques: explained at the true point
  EXPECT_GT(h_before, 10.0);  // magnitudes in three units: not
  wrong.remeasure();
  for (ForceFrame frame : {ForceFrame::kBase, ForceFrame::kLink}) {
    const double h_after = wrong.evaluateIn(frame, true, kLink, sp_.point, sp_.normal, &f_wrong);
    const double h_ref = right.evaluateIn(frame, true, kLink, sp_.point, sp_.normal, &f_right);
    EXPECT_NEAR(h_after, h_ref, 1e-6 * (1.0 + h_ref)) << static_cast<int>(frame);
    EXPECT_LT((f_wrong - f_right).norm(), 1e-6 * f_right.norm()) << static_cast<int>(frame);
    // 2 cm off the point the two agree as well: the same statistics, not only the same minimum.
    const Vec3 off = sp_.point + 0.02 * sp_.normal.unitOrthogonal();
    EXPECT_NEAR(wrong.evaluateIn(frame, true, kLink, off, sp_.normal, &f_wrong),
                right.evaluateIn(frame, true, kLink, off, sp_.normal, &f_right), 1e-6 * (1.0 + h_ref));
  }
  // Without per-snapshot magnitudes there is nothing to measure again.
  o.force_scale = false;
  EvidenceWindow plain(7, o);
  for (int k = 0; k < 300; ++k) plain.push(ws_, 1000 + 1000 * k, residual(25.0 * dir), sigma_);
  plain.setReference(kLink, sp_.point, sp_.normal, 20.0 * dir, false);
  Vec3 f0, f1;
  const double h0 = plain.evaluate(kLink, sp_.point, sp_.normal, &f0);
  plain.remeasure();
  EXPECT_EQ(plain.evaluate(kLink, sp_.point, sp_.normal, &f1), h0);
  EXPECT_EQ(f0, f1);
}

TEST_F(EvidenceWindowTest, AutoFrameFollowsAForceFixedOnTheMovingLink) {
  EvidenceOptions o = currentOnly();
  o.window = 2.0;
  o.window_samples = 40;
  o.steady_tolerance = 0.2;
  o.force_scale = true;
  o.force_frame = ForceFrame::kAuto;
  EvidenceWindow w(7, o);
  const Vec3 f_L = ws_.T_B_L[kLink].R.transpose() * (-20.0 * n_B_);  // pushing along the normal, on the link
  VecN q(7);
  DynamicsWorkspace ws(model_);
  for (int k = 0; k < 2000; ++k) {
    const double t = k * 1e-3;
    q << 0.1 + 0.5 * std::sin(t), 0.2, 0.0, 1.6 - 0.5 * std::sin(t), 0.1, 0.1 + 0.5 * std::sin(t), 0.8;
    forwardKinematics(model_, q, ws);
    Mat3N J;
    pointJacobian(model_, ws, kLink, ws.T_B_L[kLink] * sp_.point, J);
    const Vec3 f_B = ws.T_B_L[kLink].R * f_L;
    w.push(ws, 1000 + 1000 * k, J.transpose() * f_B, sigma_);
    if (k % 8 == 0) {
      Vec3 f;
      w.evaluate(kLink, sp_.point, sp_.normal, &f);
      w.setReference(kLink, sp_.point, sp_.normal, f, true);
    }
  }
  EXPECT_EQ(w.frame(), ForceFrame::kLink);
  Vec3 fl, fb;
  const double hl = w.evaluateIn(ForceFrame::kLink, true, kLink, sp_.point, sp_.normal, &fl);
  const double hb = w.evaluateIn(ForceFrame::kBase, true, kLink, sp_.point, sp_.normal, &fb);
  // Noise-free torques: next to nothing left in the link frame (the first
  // magnitudes were taken along the base frame's fit), against 40 snapshots
  // that a force fixed in the base frame cannot explain.
  EXPECT_LT(hl, 0.1);
  EXPECT_GT(hb, 100.0);
}

TEST_F(EvidenceWindowTest, AForcePerSnapshotFollowsAForceThatTurns) {
  // A soft hand dragged by the arm: the force at a fixed point on link 6
  // turns by 40 degrees over 2 s while the arm holds still.  One shared
  // direction cannot explain it; a force per snapshot can, and still tells
  // points 2 cm apart.
  EvidenceOptions o = currentOnly();
  o.window = 2.0;
  o.window_samples = 40;
  o.steady_tolerance = 0.2;
  o.force_scale = true;
  o.force_free = true;
  EvidenceWindow w(7, o);
  const Vec3 t = n_B_.unitOrthogonal();
  auto force = [&](int k) {
    const double a = (40.0 * M_PI / 180.0) * k / 2000.0;
    return Vec3(25.0 * (-std::cos(a) * n_B_ + std::sin(a) * t));
  };
  for (int k = 0; k < 2000; ++k) {
    w.push(ws_, 1000 + 1000 * k, residual(force(k)), sigma_);
    if (k % 8 == 0) {
      Vec3 f;
      w.evaluate(kLink, sp_.point, sp_.normal, &f);
      w.setReference(kLink, sp_.point, sp_.normal, f, true);
    }
  }
  EXPECT_TRUE(w.perSnapshotForce());
  Vec3 f;
  EXPECT_LT(w.evaluate(kLink, sp_.point, sp_.normal, &f), 1e-6);
  EXPECT_LT((f - force(1999)).norm(), 1e-6 * 25.0);  // the live sample's own force
  EXPECT_LT((w.liveForce(kLink, sp_.point, f) - f).norm(), 1e-12);
  Vec3 fs;
  EXPECT_GT(w.evaluateIn(ForceFrame::kBase, true, kLink, sp_.point, sp_.normal, &fs), 100.0);
  const Vec3 off = sp_.point + 0.02 * sp_.normal.unitOrthogonal();
  EXPECT_GT(w.evaluate(kLink, off, sp_.normal, &f), 10.0);
}

TEST_F(EvidenceWindowTest, ADriftingForceFollowsAFingertipHeldByFriction) {
  // A fingertip stuck by friction at a fixed point on link 6 while the hand
  // moves on at 1 cm/s through a 300 N/m spring: the push stays 25 N into
  // the surface and the tangential pull grows by 3 N/s, so over 4 s the
  // force turns by 26 degrees and grows by 10 %.  A force changing at a
  // constant rate explains it exactly; one direction with a magnitude per
  // snapshot does not.
  EvidenceOptions o = sixSecondModels();
  EvidenceWindow fixed(7, o);
  o.force_drift = true;
  EvidenceWindow drift(7, o);
  const Vec3 t = n_B_.unitOrthogonal();
  auto force = [&](int k) { return Vec3(-25.0 * n_B_ + 3.0 * (k * 1e-3) * t); };
  for (int k = 0; k < 4000; ++k) {
    const VecN r = residual(force(k));
    for (EvidenceWindow* w : {&fixed, &drift}) pushAtPoint(*w, 1000, k, r, sigma_);
  }
  EXPECT_GE(drift.snapshots(), 35);
  EXPECT_TRUE(drift.drifting());
  EXPECT_FALSE(fixed.drifting());
  Vec3 fd, ff;
  const double hd = drift.evaluate(kLink, sp_.point, sp_.normal, &fd);
  const double hf = fixed.evaluate(kLink, sp_.point, sp_.normal, &ff);
  // Exact torques: explained at the true point, but for rounding in the
  // rate's elimination (the window's sum of squares is about 1e5).
  EXPECT_LT(hd, 1e-3);
  EXPECT_GT(hf, 100.0);  // the best fixed model is not
  // The published force is the live sample's (the rate times zero).
  EXPECT_LT((drift.liveForce(kLink, sp_.point, fd) - force(3999)).norm(), 1e-6 * 25.0);
  // 2 cm off the point the drifting window still tells the points apart.
  const Vec3 off = sp_.point + 0.02 * sp_.normal.unitOrthogonal();
  EXPECT_GT(drift.evaluate(kLink, off, sp_.normal, &fd), 10.0);
}

TEST_F(EvidenceWindowTest, ADriftWaitsForTheResidualToSeeEnoughJoints) {
  // The friction-held fingertip of the test above, with the detector's
  // isolated link given at every iteration.  While the residual isolates
  // link 3 (joints 4-7 see nothing: a push on link 3 that the filter
  // publishes on a distal link), no drift; once it has isolated link 6 the
  // drift is chosen and stays although a later sample isolates link 3 (the
  // most distal isolation since the reset counts); after a reset, no
  // isolation known, no limit.
  EvidenceOptions o = sixSecondModels();
  o.force_drift = true;
  EvidenceWindow proximal(7, o), distal(7, o);
  const Vec3 t = n_B_.unitOrthogonal();
  auto force = [&](int k) { return Vec3(-25.0 * n_B_ + 3.0 * (k * 1e-3) * t); };
  int proximal_drifting = 0;
  for (int k = 0; k < 4000; ++k) {
    const VecN r = residual(force(k));
    proximal.setIsolatedLink(2);
    distal.setIsolatedLink(k >= 3000 ? 2 : kLink);
    for (EvidenceWindow* w : {&proximal, &distal}) pushAtPoint(*w, 1000, k, r, sigma_);
    proximal_drifting += proximal.drifting() ? 1 : 0;
  }
  EXPECT_GE(proximal.snapshots(), 35);
  EXPECT_EQ(proximal_drifting, 0);
  EXPECT_TRUE(distal.drifting());
  Vec3 f;
  EXPECT_GT(proximal.evaluate(kLink, sp_.point, sp_.normal, &f), 100.0);  // the fixed model's misfit
  EXPECT_LT(distal.evaluate(kLink, sp_.point, sp_.normal, &f), 1e-3);
  proximal.reset();
  for (int k = 0; k < 4000; ++k) pushAtPoint(proximal, 10000000, k, residual(force(k)), sigma_);
  EXPECT_TRUE(proximal.drifting());
}

TEST_F(EvidenceWindowTest, AStillForceKeepsTheFixedModel) {
  // A steady 20 N push with noise of the assumed sigma: a drift would only
  // fit the noise (its expected drop of 3 is charged), so it is not used
  // and the cost is the fixed model's.
  EvidenceOptions o = sixSecondModels();
  o.force_drift = true;
  EvidenceWindow w(7, o);
  Noise noise{777};
  const VecN r0 = residual(-20.0 * n_B_);
  int drifting = 0, checks = 0;
  for (int k = 0; k < 6000; ++k) {
    VecN r = r0;
    for (int j = 0; j < 7; ++j) r[j] += 0.05 * noise();
    pushAtPoint(w, 1000, k, r, VecN::Constant(7, 0.05));
    if (k % 8 == 0 && k >= 1000) {
      ++checks;
      drifting += w.drifting() ? 1 : 0;
    }
  }
  EXPECT_GE(w.snapshots(), 50);
  // At most a few per cent of the iterations (a 3-sigma charge).
  EXPECT_LE(drifting, checks / 20);
  EXPECT_FALSE(w.drifting());
}

TEST_F(EvidenceWindowTest, ForgettingDropsTheOldPointNotAStillOne) {
  EvidenceOptions o = currentOnly();
  o.window = 6.0;
  o.window_samples = 60;
  o.force_scale = true;
  o.forgetting = true;
  EvidenceWindow w(7, o);
  SurfacePoint sp2;
  surfaces_.closestTouchablePoint(kLink, sp_.point + 0.03 * sp_.normal.unitOrthogonal(), &sp2);
  // Exact torques plus noise of the assumed sigma.
  Noise noise{12345};
  auto feed = [&](const SurfacePoint& p, int from, int to) {
    Mat3N J;
    pointJacobian(model_, ws_, kLink, ws_.T_B_L[kLink] * p.point, J);
    const Vec3 f = -20.0 * (ws_.T_B_L[kLink].R * p.normal);
    for (int k = from; k < to; ++k) {
      VecN r = J.transpose() * f;
      for (int j = 0; j < 7; ++j) r[j] += 0.05 * noise();
      w.push(ws_, 1000 + 1000 * k, r, VecN::Constant(7, 0.05));
      if (k % 8 == 0) {
        Vec3 fit;
        w.evaluate(kLink, p.point, p.normal, &fit);
        w.setReference(kLink, p.point, p.normal, fit, true);
      }
    }
  };
  feed(sp_, 0, 4000);  // 4 s still at the first point
  EXPECT_EQ(w.forgotten(), 0);
  EXPECT_GE(w.snapshots(), 35);
  feed(sp2, 4000, 4300);  // the point jumps 3 cm; the estimate follows it
  EXPECT_GT(w.forgotten(), 30);
  EXPECT_LE(w.snapshots(), 4);
  Vec3 f1, f2;
  EXPECT_LT(w.evaluate(kLink, sp2.point, sp2.normal, &f2), w.evaluate(kLink, sp_.point, sp_.normal, &f1));
}

// translateStats: the translated form at p is the original's at p + d, in
// both frames and scales, every link, to rounding.
TEST_F(EvidenceWindowTest, TranslatedStatsAreTheFormAtTheShiftedPoint) {
  Noise noise{4242};
  int compared = 0;
  forEachLinkStats([&](const LinkStats& st, int b) {
    for (int k = 0; k < 20; ++k) {
      const Vec3 d(0.03 * noise(), 0.03 * noise(), 0.03 * noise());
      const Vec3 p(0.05 * noise(), 0.05 * noise(), 0.05 * noise());
      LinkStats moved;
      translateStats(st, d, &moved);
      Quadratic want, got;
      want.add(st, Vec3(p + d));
      got.add(moved, p);
      EXPECT_LT((got.A - want.A).norm(), 1e-12 * std::max(1.0, want.A.norm()));
      EXPECT_LT((got.c - want.c).norm(), 1e-12 * std::max(1.0, want.c.norm()));
      EXPECT_EQ(got.s, want.s);
      // Not the form at p itself (d is far above the tolerance).
      Quadratic at_p;
      at_p.add(st, p);
      if (b >= 1) {
        EXPECT_GT((at_p.A - want.A).norm(), 1e-6 * want.A.norm());
      }
      ++compared;
    }
  });
  EXPECT_EQ(compared, 2 * 2 * 7 * 20);
}

/// A fingertip of radius rho on link kLink that keeps its orientation while
/// the arm turns the link under it: no slip, so the contact moves on the
/// link by -rho dTheta x n (Theta: the link's turn in its own frame,
/// integrated here from the joint rates, apart from the window's own
/// integration of successive orientations).  The force stays 20 N into the
/// surface, fixed in the base frame.  Feeds 5 s at 1 kHz, the reference set
/// every 8 samples at the true point; rho = 0: a still contact.
struct RollingRun {
  double radius = 0.0;
  int rolling_iterations = 0;  // iterations (after 2 s) with a radius in use
  int checks = 0;
  double cost_true = 0.0;   // at the end, at the true point
  double cost_start = 0.0;  // ... at where the contact was 4 s before
  double radius_end = 0.0;
  double moved = 0.0;  // m, the contact's path over the run
};

TEST_F(EvidenceWindowTest, ARollingFingertipIsFollowedAndAStillOneIsNot) {
  auto run = [&](double rho, bool rolling, double noise_std) {
    EvidenceOptions o = sixSecondModels();
    o.force_drift = true;
    o.rolling = rolling;
    EvidenceWindow w(7, o);
    DynamicsWorkspace ws(model_);
    Noise noise{99};
    VecN q0(7), q(7), qd(7);
    q0 << 0.1, 0.2, 0.0, 1.6, 0.1, 0.1, 0.8;
    Vec3 theta = Vec3::Zero();
    const Vec3 n_L = sp_.normal;
    const Vec3 p0 = sp_.point;
    RollingRun out;
    Vec3 p_start = p0, p = p0;
    const Vec3 f = -20.0 * n_B_;
    for (int k = 0; k < 5000; ++k) {
      const double t = 1e-3 * k;
      for (int j = 0; j < 7; ++j) {
        const double a = 0.25 * std::sin(0.3 * j + 1.0), om = 2.0 * 3.14159265358979 * 0.15 * (1.0 + 0.1 * j);
        q[j] = q0[j] + a * std::sin(om * t);
        qd[j] = a * om * std::cos(om * t);
      }
      forwardKinematics(model_, q, ws);
      // The contact now: p0 - rho Theta x n (Theta from the joint rates).
      p = p0 - rho * theta.cross(n_L);
      if (k == 1000) p_start = p;
      Mat3N J;
      pointJacobian(model_, ws, kLink, ws.T_B_L[kLink] * p, J);
      VecN r = J.transpose() * f;
      for (int j = 0; j < 7; ++j) r[j] += noise_std * noise();
      w.push(ws, 1000 + 1000 * k, r, VecN::Constant(7, std::max(noise_std, 0.01)));
      if (k % 8 == 0) {
        Vec3 fit;
        w.evaluate(kLink, p, n_L, &fit);
        w.setReference(kLink, p, n_L, fit, true);
        if (k >= 2000) {
          ++out.checks;
          out.rolling_iterations += w.rollingRadius() > 0.0 ? 1 : 0;
        }
      }
      Vec3 omega_B = Vec3::Zero();
      for (int j = 0; j <= kLink; ++j) omega_B += ws.z_B[j] * qd[j];
      theta += 1e-3 * (ws.T_B_L[kLink].R.transpose() * omega_B);
    }
    Vec3 fit;
    out.cost_true = w.evaluate(kLink, p, n_L, &fit);
    out.cost_start = w.evaluate(kLink, p_start, n_L, &fit);
    out.radius_end = w.rollingRadius();
    out.moved = (p - p0).norm();
    return out;
  };
  // 1.5 cm rolling, exact torques but for 0.01 N m of noise.
  const RollingRun on = run(0.015, true, 0.01);
  const RollingRun off = run(0.015, false, 0.01);
  EXPECT_GT(on.moved, 0.003);  // the test moves the contact millimetres
  EXPECT_NEAR(on.radius_end, 0.015, 0.004);
  EXPECT_GE(on.rolling_iterations, on.checks * 9 / 10);
  // The window explains the rolling contact at its point now, and tells it
  // from where it was: without the radius the window cannot.
  const int terms = 31;
  EXPECT_LT(on.cost_true, 3.0 * 7 * terms);
  EXPECT_GT(off.cost_true, 10.0 * on.cost_true);
  EXPECT_GT(on.cost_start, 10.0 * on.cost_true);
  // A still contact under noise of the assumed sigma: a radius would fit the
  // noise only (charged), so it is seldom used.
  const RollingRun still = run(0.0, true, 0.05);
  EXPECT_LE(still.rolling_iterations, still.checks / 10);
  EXPECT_EQ(off.rolling_iterations, 0);
}

// snapshotStats' prefix sums against the term-by-term sums, in both frames,
// over poses, residuals and noise levels (with a 12-joint-like spread of
// magnitudes: every sum to 1e-12 of its size).
TEST_F(EvidenceWindowTest, SnapshotStatsAreTheSumsOverTheJoints) {
  Noise noise{31337};
  int compared = 0;
  for (int pose = 0; pose < 10; ++pose) {
    VecN q(7);
    for (int j = 0; j < 7; ++j) q[j] = 0.7 * noise();
    DynamicsWorkspace ws(model_);
    forwardKinematics(model_, q, ws);
    Snapshot snap;
    for (int b = 0; b < 7; ++b) {
      snap.R[b] = ws.T_B_L[b].R;
      snap.o[b] = ws.T_B_L[b].p;
      snap.z[b] = ws.z_B[b];
    }
    snap.r = VecN(7);
    snap.inv_sigma = VecN(7);
    for (int j = 0; j < 7; ++j) {
      snap.r[j] = 5.0 * noise();
      snap.inv_sigma[j] = 1.0 / (0.05 + 0.1 * std::abs(noise()));
    }
    for (ForceFrame frame : {ForceFrame::kBase, ForceFrame::kLink}) {
      const double scale = pose % 2 == 0 ? 1.0 : 0.3 + std::abs(noise());
      LinkStats got[7], want[7];
      snapshotStats(snap, 7, got, frame, scale);
      snapshotStatsBySums(snap, 7, want, frame, scale);
      for (int b = 0; b < 7; ++b) {
        auto close = [&](const auto& x, const auto& y) {
          EXPECT_LE((x - y).norm(), 1e-12 * std::max(1.0, y.norm())) << "pose " << pose << " link " << b + 1;
        };
        for (int a = 0; a < 3; ++a) {
          for (int c = 0; c < 3; ++c) close(got[b].T[a][c], want[b].T[a][c]);
          close(got[b].U[a], want[b].U[a]);
        }
        close(got[b].V, want[b].V);
        close(got[b].C, want[b].C);
        close(got[b].c0, want[b].c0);
        EXPECT_EQ(got[b].s, want[b].s);
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, 10 * 2 * 7);
}

// The particles' fast path against the general one: PointQuadratic (one
// polynomial of the six distinct entries) against quadraticAt's sums, on the
// statistics of real snapshots in both frames and with a magnitude scale.
TEST_F(EvidenceWindowTest, PointQuadraticAgreesWithQuadraticAt) {
  Noise noise{777};
  int compared = 0;
  forEachLinkStats([&](const LinkStats& st, int) {
    LinkStats sum = st;
    sum.add(st);  // two terms, as the window and the live sample
    PointQuadratic pq;
    pq.set(sum);
    for (int k = 0; k < 50; ++k) {
      const Vec3 p(0.05 * noise(), 0.05 * noise(), 0.05 * noise());
      Quadratic q;
      q.add(sum, p);
      Mat3 A;
      Vec3 c;
      double s = 0.0;
      pq.at(p, &A, &c, &s);
      const double tol = 1e-12 * std::max(1.0, q.A.norm());
      EXPECT_LT((A - q.A).norm(), tol);
      EXPECT_EQ(A, A.transpose());  // exactly symmetric
      EXPECT_LT((c - q.c).norm(), 1e-12 * std::max(1.0, q.c.norm()));
      EXPECT_EQ(s, q.s);
      ++compared;
    }
  });
  EXPECT_EQ(compared, 2 * 2 * 7 * 50);
}

// PointQuadratic::at (two entries to an SSE2 register where the build has
// them) against its sums written out one entry at a time, in its order:
// the same bits, for coefficients and points over many magnitudes.
TEST_F(EvidenceWindowTest, PointQuadraticAtGivesTheBitsOfItsSumsInOrder) {
  Noise noise{2718};
  int compared = 0;
  for (int k = 0; k < 500; ++k) {
    PointQuadratic pq;
    const double mag = std::pow(10.0, -6 + (k % 13));
    for (auto& row : pq.a)
      for (double& v : row) v = mag * noise();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) pq.C(i, j) = mag * noise();
      pq.c0[i] = mag * noise();
    }
    pq.s = mag;
    const Vec3 p = std::pow(10.0, -3 + (k % 4)) * Vec3(noise(), noise(), noise());
    const double x = p[0], y = p[1], z = p[2];
    const double m[10] = {1.0, x, y, z, x * x, x * y, x * z, y * y, y * z, z * z};
    double e[6];
    for (int j = 0; j < 6; ++j) {
      volatile double sum = pq.a[0][j];  // one rounding per step, in order
      for (int q = 1; q < 10; ++q) {
        volatile double prod = pq.a[q][j] * m[q];
        sum = sum + prod;
      }
      e[j] = sum;
    }
    Mat3 A;
    Vec3 c;
    double s = 0.0;
    pq.at(p, &A, &c, &s);
    const int entry[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        ASSERT_EQ(A(i, j), e[entry[i][j]]) << "k " << k << " entry " << i << j;
        ++compared;
      }
    const Vec3 c_ref = pq.C * p + pq.c0;
    ASSERT_EQ(c, c_ref);
    ASSERT_EQ(s, pq.s);
  }
  EXPECT_EQ(compared, 500 * 9);
}

// The adjugate solve against Eigen's decomposition (the minimum of
// f^T A f - 2 c^T f): the same force where it answers, no answer where A is
// near singular (the decomposition may truncate there).
TEST_F(EvidenceWindowTest, SolveSpd3AgreesWithTheEigenDecomposition) {
  Noise noise{4242};
  int solved = 0, refused = 0;
  for (int k = 0; k < 2000; ++k) {
    // A = Q diag(l) Q^T with eigenvalues spread over up to 12 decades.
    const Eigen::Quaterniond qr(noise(), noise(), noise(), noise());
    const Mat3 Q = qr.normalized().toRotationMatrix();
    const double decades = 12.0 * (k % 13) / 12.0;
    const Vec3 l(std::pow(10.0, 3.0), std::pow(10.0, 3.0 - 0.5 * decades), std::pow(10.0, 3.0 - decades));
    const Mat3 A = Q * l.asDiagonal() * Q.transpose();
    const Vec3 c(noise(), noise(), noise());
    Vec3 f;
    if (!solveSpd3(A, c, &f)) {
      ++refused;
      // Refused only where det A / trace(A)^3 (a lower bound of the
      // eigenvalues' ratio) is under 1e-6.
      EXPECT_LT(l.prod() / std::pow(l.sum(), 3), 1.0001e-6);
      continue;
    }
    ++solved;
    Eigen::SelfAdjointEigenSolver<Mat3> es(A);
    const Vec3 ref =
        es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() * es.eigenvectors().transpose() * c;
    const double cond = l.maxCoeff() / l.minCoeff();
    EXPECT_LT((f - ref).norm(), 1e-14 * cond * std::max(1.0, ref.norm())) << "cond " << cond;
  }
  EXPECT_GT(solved, 500);
  EXPECT_GT(refused, 500);
}

}  // namespace
}  // namespace contact
