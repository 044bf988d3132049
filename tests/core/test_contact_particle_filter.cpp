// The contact particle filter through the whole pipeline, on exact data with
// sensor noise: a fast subset of the accuracy cases, with bounds loose enough
// for a short run and tight enough to fail a broken filter.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "contact/contact_estimator.hpp"
#include "test_support.hpp"

namespace contact {
namespace {

using testing::makeSynthetic;
using testing::SyntheticSpec;

EstimatorConfig defaultConfig(int n) {
  EstimatorConfig cfg;
  cfg.observer.gain = VecN::Constant(n, 100.0);
  cfg.detector.base_threshold = VecN::Constant(n, 0.3);
  return cfg;
}

class CpfTest : public ::testing::Test {
 protected:
  CpfTest() : model_(loadUrdf(testing::kLwrUrdf)), surfaces_(model_) {}

  /// A push of `mag` N at the surface point nearest p_L on link b, tilted
  /// `tilt` rad from the inward normal about the link's joint axis, fixed in
  /// the base frame at its onset pose.
  SyntheticSpec push(int b, const Vec3& p_L, double mag, double tilt) {
    SyntheticSpec spec;
    SurfacePoint sp;  // the point on the surface, so that spec.p_L is the truth
    surfaces_.closestTouchablePoint(b, p_L, &sp);
    spec.force = testing::ForceModel::kTiltedNormalFixedInBase;
    spec.link = b;
    spec.p_L = sp.point;
    spec.magnitude = mag;
    spec.tilt_deg = tilt * 180.0 / M_PI;
    spec.tilt_axis_L = model_.links[b].axis;
    spec.onset = 0.5;
    spec.duration = 4.0;
    spec.torque_noise = 0.1;
    spec.velocity_noise = 1e-3;
    return spec;
  }

  struct Final {
    CpfOutput cpf;
    PinvResult pinv;
    Vec3 f_B = Vec3::Zero();  ///< the true force at the last sample
  };
  Final run(const SyntheticSpec& spec, const EstimatorConfig& cfg) {
    ContactEstimator est(model_, surfaces_, cfg);
    const auto data = makeSynthetic(model_, spec, &surfaces_);
    EstimatorOutput out;
    for (const auto& s : data.samples) est.step(s, out);
    return Final{out.cpf, out.pinv, data.truth.back().f_B};
  }

  RobotModel model_;
  LinkSurfaces surfaces_;
};

TEST_F(CpfTest, LocalisesTheWristContact) {
  const SyntheticSpec spec = push(5, Vec3(-0.043, -0.0495, -0.023), 20.0, 25.0 * M_PI / 180);
  const Final f = run(spec, defaultConfig(7));
  ASSERT_TRUE(f.cpf.active);
  ASSERT_GE(f.cpf.num_modes, 1);
  const ContactMode& m = f.cpf.modes[0];
  EXPECT_EQ(m.link, 5);
  EXPECT_LT((m.p_L - spec.p_L).norm(), 0.005);
  ASSERT_NEAR(f.f_B.norm(), 20.0, 1e-9);
  EXPECT_LT((m.f_B - f.f_B).norm(), 0.05 * f.f_B.norm());
  EXPECT_GT(m.probability, 0.8);
  EXPECT_LT(m.spread, 0.01);
}

/// Steps a filter on an exact link-6 push with the seed pseudoinversion would
/// give at a push's onset: the first `early` samples on link 5 (the wrist's
/// torque still under its threshold), then on link 6 (exact or not,
/// isolation naming joint 6 or not); the iteration counter at each sample.
std::vector<int> onsetIterations(const RobotModel& model, const LinkSurfaces& surfaces, int early, bool exact,
                                 bool isolated, std::int64_t late_us) {
  DynamicsWorkspace ws(model);
  VecN q(7);
  q << 0.1, 0.3, -0.2, 1.6, 0.2, 0.4, 0.8;
  forwardKinematics(model, q, ws);
  SurfacePoint sp5, sp6;
  surfaces.closestTouchablePoint(4, Vec3(0.06, 0.0, 0.03), &sp5);
  surfaces.closestTouchablePoint(5, Vec3(-0.05, -0.05, -0.02), &sp6);
  const Vec3 f_B = -20.0 * (ws.T_B_L[5].R * sp6.normal);
  Mat3N J;
  pointJacobian(model, ws, 5, ws.T_B_L[5] * sp6.point, J);
  const VecN r = J.transpose() * f_B;
  const VecN sigma = VecN::Constant(7, 0.05);
  ContactParticleFilter cpf(model, surfaces, CpfConfig());
  std::vector<int> it;
  CpfOutput out;
  for (int k = 0; k < 60; ++k) {
    CpfInput in;
    in.utime = 1000000 + 1000 * k + (k >= early ? late_us : 0);
    in.r = &r;
    in.sigma = &sigma;
    const bool onset = k < early;
    in.have_seed = true;
    in.seed_link = onset ? 4 : 5;
    in.seed_p_L = onset ? sp5.point : sp6.point;
    in.seed_f_B = f_B;
    in.seed_exact = onset || exact;
    in.candidates = onset || !isolated ? 0b1110000u : 0b1100000u;
    cpf.step(ws, in, out);
    it.push_back(out.iteration);
  }
  return it;
}

TEST_F(CpfTest, FollowsPseudoinversionToAMoreDistalLinkAtAPushsOnset) {
  const int early = 10;
  // Isolation names joint 6, or pseudoinversion's point on link 6 is exact:
  // the filter starts again there after 5 samples (its iteration count
  // starts again).
  for (bool exact : {false, true}) {
    const std::vector<int> it = onsetIterations(model_, surfaces_, early, exact, !exact, 0);
    EXPECT_GE(it[early - 1], 1) << "exact " << exact;
    EXPECT_EQ(it[early + 4], 0) << "exact " << exact;
    EXPECT_GE(it[early + 3], 1) << "exact " << exact;  // not before the 5th sample
  }
  // Neither (a rank-deficient link's point), or after the onset: no restart.
  for (std::int64_t late : {std::int64_t(0), std::int64_t(300000)}) {
    const std::vector<int> it = onsetIterations(model_, surfaces_, early, late > 0, late > 0, late);
    for (int k = 1; k < 60; ++k) EXPECT_GE(it[k], it[k - 1]) << "late " << late << " at " << k;
  }
}

TEST_F(CpfTest, KeepsBothShoulderRayModesOnLinkThree) {
  // The ray's direction is fixed by the arm's motion: it takes seconds.
  SyntheticSpec spec = push(2, Vec3(-0.032, -0.052, 0.061), 30.0, 25.0 * M_PI / 180);
  spec.duration = 8.0;
  const Final f = run(spec, defaultConfig(7));
  ASSERT_TRUE(f.cpf.active);
  ASSERT_GE(f.cpf.num_modes, 2);
  double best = 1e9, psum = 0.0;
  for (int k = 0; k < f.cpf.num_modes; ++k) {
    EXPECT_EQ(f.cpf.modes[k].link, 2);
    best = std::min(best, (f.cpf.modes[k].p_L - spec.p_L).norm());
    psum += f.cpf.modes[k].probability;
    EXPECT_GT(f.cpf.modes[k].probability, 0.0);
  }
  // The benchmark holds the full-length scenario to 1 cm; this 8 s run gets 2.
  EXPECT_LT(best, 0.02);
  EXPECT_NEAR(psum, 1.0, 1e-9);
  // Pseudoinversion alone fails here, as in the paper.
  EXPECT_GT((f.pinv.p_L - spec.p_L).norm(), 0.03);
}

TEST_F(CpfTest, FindsTheConcurrencyPointsFromTheModel) {
  ContactParticleFilter cpf(model_, surfaces_, CpfConfig());
  Vec3 O;
  ASSERT_TRUE(cpf.concurrencyPoint(1, &O));  // joints 1, 2 meet at the shoulder
  EXPECT_LT(O.norm(), 1e-9);
  ASSERT_TRUE(cpf.concurrencyPoint(2, &O));  // joints 1..3 too; O is 0.2 m below link 3's origin
  EXPECT_LT((O - Vec3(0, 0, -0.2)).norm(), 1e-9);
  EXPECT_FALSE(cpf.concurrencyPoint(3, &O));  // joint 4 misses it
  EXPECT_FALSE(cpf.concurrencyPoint(6, &O));
}

// The balanced schedule: as many samples per iteration as before, each
// sample's share of the particles sized so that the one that resamples and
// the one that ends the iteration (weights, modes) do no more than the
// others, and each share mixes the generation's kinds of particles (drawn
// last: hypotheses and injected ones).
TEST_F(CpfTest, BalancedBatchesKeepTheIterationAndMixTheGeneration) {
  struct Case {
    int M, ppc;
  };
  for (const Case c : {Case{200, 25}, Case{50, 25}, Case{100, 7}, Case{1000, 25}, Case{200, 200}, Case{10, 3},
                       Case{7, 1}, Case{30, 29}}) {
    for (bool balanced : {false, true}) {
      CpfConfig cfg;
      cfg.num_particles = c.M;
      cfg.particles_per_cycle = c.ppc;
      cfg.balanced_batches = balanced;
      const ContactParticleFilter cpf(model_, surfaces_, cfg);
      const int nb = cpf.samplesPerIteration();
      const std::string what =
          "M " + std::to_string(c.M) + " per cycle " + std::to_string(c.ppc) + (balanced ? " balanced" : " in order");
      ASSERT_EQ(nb, (c.M + c.ppc - 1) / c.ppc) << what;
      ASSERT_EQ(cpf.batchEnd(nb - 1), c.M) << what;
      std::vector<int> size(nb);
      for (int b = 0; b < nb; ++b) {
        size[b] = cpf.batchEnd(b) - (b > 0 ? cpf.batchEnd(b - 1) : 0);
        EXPECT_GE(size[b], 1) << what << " sample " << b;
        if (!balanced) {
          EXPECT_EQ(size[b], std::min(c.ppc, c.M - b * c.ppc)) << what;
        }
      }
      std::vector<int> seen(c.M, 0), tail(nb, 0);
      for (int k = 0; k < c.M; ++k) {
        const int slot = cpf.slotOf(k);
        ASSERT_GE(slot, 0);
        ASSERT_LT(slot, c.M);
        ++seen[slot];
        if (!balanced) {
          EXPECT_EQ(slot, k) << what;
        }
        int b = 0;
        while (cpf.batchEnd(b) <= slot) ++b;
        if (k >= c.M - c.M / 5) ++tail[b];  // the last fifth drawn
      }
      for (int k = 0; k < c.M; ++k) EXPECT_EQ(seen[k], 1) << what << ": a permutation";
      if (!balanced || nb < 3 || c.M < 50) continue;  // too few particles to move any
      // The resampling and the iteration's end take the place of particles.
      for (int b = 1; b + 1 < nb; ++b) {
        EXPECT_LT(size[0], size[b]) << what;
        EXPECT_LT(size[nb - 1], size[b]) << what;
      }
      // The last fifth drawn: in every share in proportion to its size.
      for (int b = 0; b < nb; ++b) EXPECT_NEAR(tail[b], 0.2 * size[b], 1.0) << what << " sample " << b;
    }
  }
  // The default: 14 + 6 x 30 (one of 29) + 7 over the 8 samples of an iteration.
  const ContactParticleFilter cpf(model_, surfaces_, CpfConfig());
  ASSERT_EQ(cpf.samplesPerIteration(), 8);
  EXPECT_EQ(cpf.batchEnd(0), 14);
  EXPECT_EQ(cpf.batchEnd(6), 193);
  EXPECT_EQ(cpf.batchEnd(7), 200);
  // The iteration still ends every 8 samples (the filter starts again at
  // sample 10 + 4, FollowsPseudoinversionToAMoreDistalLinkAtAPushsOnset).
  const std::vector<int> it = onsetIterations(model_, surfaces_, 10, true, false, 0);
  for (int k = 14; k < 60; ++k) EXPECT_EQ(it[k], (k - 14 + 1) / 8) << "sample " << k;
}

TEST_F(CpfTest, IsDeterministicForAGivenSeed) {
  const SyntheticSpec spec = push(4, Vec3(0.06, 0.0, 0.1), 25.0, 20.0 * M_PI / 180);
  const Final a = run(spec, defaultConfig(7));
  const Final b = run(spec, defaultConfig(7));
  ASSERT_EQ(a.cpf.num_modes, b.cpf.num_modes);
  for (int k = 0; k < a.cpf.num_modes; ++k) {
    EXPECT_EQ(a.cpf.modes[k].p_L, b.cpf.modes[k].p_L);
    EXPECT_EQ(a.cpf.modes[k].f_B, b.cpf.modes[k].f_B);
    EXPECT_EQ(a.cpf.modes[k].probability, b.cpf.modes[k].probability);
  }
}

TEST_F(CpfTest, ThePapersPlainFilterStillConvergesOnTheWrist) {
  const SyntheticSpec spec = push(5, Vec3(-0.043, -0.0495, -0.023), 20.0, 25.0 * M_PI / 180);
  EstimatorConfig cfg = defaultConfig(7);
  cfg.cpf.paper_mode = true;
  const Final f = run(spec, cfg);
  ASSERT_TRUE(f.cpf.active);
  ASSERT_EQ(f.cpf.num_modes, 1);
  EXPECT_EQ(f.cpf.modes[0].link, 5);
  EXPECT_LT((f.cpf.modes[0].p_L - spec.p_L).norm(), 0.02);
  EXPECT_EQ(f.cpf.modes[0].probability, 1.0);
}

/// A press on link 6 whose filter starts from a wrong point (pseudoinversion's
/// seed wrong_L, 5-9 cm from the truth), the force ramping to 20 N in 0.2 s
/// while the arm moves at up to 0.15 rad/s; the exact residual with 0.02 N m
/// of noise. The published mode (link, point) after `seconds`, and the
/// scale challenges taken.
struct LockIn {
  int link = -1;
  Vec3 p_L = Vec3::Zero();
  int challenges = 0;
  Vec3 truth = Vec3::Zero();
};
LockIn wrongStart(const RobotModel& model, const LinkSurfaces& surfaces, bool challenge, double seconds,
                  const Vec3& wrong_L) {
  DynamicsWorkspace ws(model);
  VecN q0(7);
  q0 << 0.1, 0.3, -0.2, 1.6, 0.2, 0.4, 0.8;
  SurfacePoint truth, wrong;
  surfaces.closestTouchablePoint(5, Vec3(-0.05, -0.05, -0.02), &truth);
  surfaces.closestTouchablePoint(5, wrong_L, &wrong);
  forwardKinematics(model, q0, ws);
  const Vec3 f_dir = -(ws.T_B_L[5].R * truth.normal);  // fixed in the base frame
  const VecN sigma = VecN::Constant(7, 0.05);
  CpfConfig cfg;
  cfg.scale_challenge = challenge;
  ContactParticleFilter cpf(model, surfaces, cfg);
  Sampler noise(7);
  CpfOutput out;
  Mat3N J;
  const int samples = static_cast<int>(seconds * 1000);
  for (int k = 0; k < samples; ++k) {
    const double t = 1e-3 * k;
    VecN q = q0;
    for (int j = 0; j < 7; ++j) q[j] += 0.3 * std::sin(0.5 * t + j);  // up to 0.15 rad/s
    forwardKinematics(model, q, ws);
    pointJacobian(model, ws, 5, ws.T_B_L[5] * truth.point, J);
    const double mag = 20.0 * std::min(1.0, t / 0.2 + 0.05);
    VecN r = J.transpose() * (mag * f_dir);
    for (int j = 0; j < 7; ++j) r[j] += 0.02 * noise.normal();
    CpfInput in;
    in.utime = 1000000 + 1000 * k;
    in.r = &r;
    in.sigma = &sigma;
    in.have_seed = true;
    in.seed_link = 5;
    in.seed_p_L = wrong.point;
    in.seed_f_B = mag * f_dir;
    in.candidates = 0b1100000u;
    cpf.step(ws, in, out);
  }
  LockIn res;
  res.truth = truth.point;
  res.challenges = cpf.scaleChallenges();
  if (out.active && out.num_modes > 0) {
    res.link = out.modes[0].link;
    res.p_L = out.modes[0].p_L;
  }
  return res;
}

TEST_F(CpfTest, AScaleChallengeLeavesAFilterThatFoundThePointAlone) {
  // On exact data the filter leaves the wrong start by itself: no challenge
  // may fire (every condition of one holds only against a published mode the
  // data rule out), so the estimate is the same to the bit. The challenge's
  // gain, on the MuJoCo plant's pushes that stayed where they started, is
  // tests/python/test_scale_challenge.py's.
  for (const Vec3& w : {Vec3(-0.05, 0.0, 0.02), Vec3(0.05, -0.05, 0.03), Vec3(0.0, -0.06, 0.05)}) {
    const LockIn off = wrongStart(model_, surfaces_, false, 9.0, w);
    const LockIn on = wrongStart(model_, surfaces_, true, 9.0, w);
    EXPECT_EQ(off.challenges, 0);
    EXPECT_EQ(on.challenges, 0) << w.transpose();
    EXPECT_EQ(on.link, 5);
    EXPECT_EQ(on.p_L, off.p_L) << w.transpose();
    EXPECT_LT((on.p_L - on.truth).norm(), 0.001) << w.transpose();
  }
}

TEST(WidenByMixture, ASpreadCoversTheModesOnItsLinkAndNoOther) {
  // Two modes on link 2, 0.1 m apart (p 0.6 and 0.4, spreads 1 and 2 cm), one
  // on link 4 and one on link 2 without probability.
  ContactMode m[4];
  m[0].link = 2, m[0].p_L = Vec3(0.0, 0.0, 0.0), m[0].probability = 0.6, m[0].spread = 0.01;
  m[1].link = 2, m[1].p_L = Vec3(0.1, 0.0, 0.0), m[1].probability = 0.4, m[1].spread = 0.02;
  m[2].link = 4, m[2].p_L = Vec3(0.0, 0.3, 0.0), m[2].probability = 0.2, m[2].spread = 0.005;
  m[3].link = 2, m[3].p_L = Vec3(0.0, 0.0, 0.5), m[3].probability = 0.0, m[3].spread = 0.003;
  widenByMixture(m, 4, 0.15);
  // sqrt(0.6 (0.01^2) + 0.4 (0.02^2 + 0.1^2)) and sqrt(0.6 (0.01^2 + 0.1^2) + 0.4 (0.02^2))
  EXPECT_NEAR(m[0].spread, std::sqrt(0.6 * 1e-4 + 0.4 * (4e-4 + 1e-2)), 1e-12);
  EXPECT_NEAR(m[1].spread, std::sqrt(0.6 * (1e-4 + 1e-2) + 0.4 * 4e-4), 1e-12);
  EXPECT_NEAR(m[0].spread, 0.06496, 1e-5);
  EXPECT_EQ(m[2].spread, 0.005);  // alone on its link
  // A mode without probability weighs nothing, but its own spread widens
  // to the mixture about its point (0.5 m from the others: the cap).
  EXPECT_EQ(m[3].spread, 0.15);
}

TEST(WidenByMixture, NeverNarrowsAndKeepsALoneModesSpread) {
  ContactMode m[2];
  m[0].link = 1, m[0].p_L = Vec3(0.0, 0.0, 0.0), m[0].probability = 0.5, m[0].spread = 0.04;
  m[1].link = 1, m[1].p_L = Vec3(0.001, 0.0, 0.0), m[1].probability = 0.5, m[1].spread = 0.001;
  widenByMixture(m, 2, 0.15);
  EXPECT_EQ(m[0].spread, 0.04);  // the mixture about it (2.8 cm) is narrower than its own
  EXPECT_NEAR(m[1].spread, std::sqrt(0.5 * (0.04 * 0.04 + 1e-6) + 0.5 * 1e-6), 1e-12);
  ContactMode one[1];
  one[0].link = 3, one[0].probability = 1.0, one[0].spread = 0.002;
  widenByMixture(one, 1, 0.15);
  EXPECT_EQ(one[0].spread, 0.002);
}

}  // namespace
}  // namespace contact
