// Eq. 12 and the resampler on their own: weights, low-variance resampling,
// per-mode shares, the concurrency-ray hypotheses and the uniform injection.
#include "contact/resampler.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include <cmath>

#include "test_support.hpp"

namespace contact {
namespace {

class ResamplerTest : public ::testing::Test {
 protected:
  ResamplerTest() : model_(loadUrdf(testing::kLwrUrdf)), surfaces_(model_), structure_(model_) {}

  /// M particles on link 5, particle i at x = i mm; next sized alike.
  Particles row(int M) {
    Particles P;
    P.resize(M);
    next_.resize(M);
    for (int i = 0; i < M; ++i) {
      P.link[i] = 5;
      P.point_L[i] = Vec3(0.001 * i, 0.0, 0.0);
    }
    return P;
  }
  static ResamplerOptions plain() {
    ResamplerOptions o;
    o.uniform_share = 0.0;
    o.mode_preserving = false;
    o.structure_hypotheses = false;
    return o;
  }
  int copiesOf(const Particles& P, int i, int M) const {
    int n = 0;
    for (int k = 0; k < M; ++k) n += next_.link[k] == P.link[i] && next_.point_L[k] == P.point_L[i];
    return n;
  }

  RobotModel model_;
  LinkSurfaces surfaces_;
  ModelStructure structure_;
  Particles next_;
  Sampler rng_{7};
};

TEST(NormaliseWeights, Eq12) {
  Particles P;
  P.resize(4);
  P.logl = {-1000.0, -1000.0 + std::log(3.0), -2000.0, -1000.0};
  normaliseWeights(P, 4);
  EXPECT_NEAR(P.weight[0], 0.2, 1e-12);  // 1 : 3 : 0 : 1, relative to the best
  EXPECT_NEAR(P.weight[1], 0.6, 1e-12);
  EXPECT_EQ(P.weight[2], 0.0);
  EXPECT_NEAR(P.weight[0] + P.weight[1] + P.weight[2] + P.weight[3], 1.0, 1e-15);
  EXPECT_EQ(P.order, (std::vector<int>{1, 0, 3, 2}));  // heaviest first, ties by index
}

TEST(NormaliseWeights, OrderIsTheIndexSortsOnTiesAndUnderflow) {
  // The (weight, index) pair sort against the sort of indices by their
  // weights it replaced, on 200 particles with repeated log-likelihoods and
  // many that underflow to weight 0 (ties broken by index).
  std::mt19937 gen(3);
  std::uniform_int_distribution<int> pick(0, 39);
  for (int rep = 0; rep < 50; ++rep) {
    const int M = 200;
    Particles P;
    P.resize(M);
    for (int i = 0; i < M; ++i) {
      const int k = pick(gen);
      P.logl[i] = k < 20 ? -3.0 * k : -1000.0 - k;  // half of them exp(-1000) below the best: 0
    }
    normaliseWeights(P, M);
    std::vector<int> ref(M);
    for (int i = 0; i < M; ++i) ref[i] = i;
    std::sort(ref.begin(), ref.end(),
              [&](int a, int b) { return P.weight[a] > P.weight[b] || (P.weight[a] == P.weight[b] && a < b); });
    ASSERT_EQ(P.order, ref) << "rep " << rep;
    int zeros = 0;
    for (int i = 0; i < M; ++i) zeros += P.weight[i] == 0.0;
    EXPECT_GT(zeros, 50);
  }
}

/// The iteration's way: batches into the logl order (sortLoglBatch), then
/// the weights' order from it (normaliseWeightsPresorted).
void weighInBatches(Particles& P, int M, int per_batch) {
  for (int b = 0; b < M; b += per_batch) sortLoglBatch(P, b, std::min(M, b + per_batch));
  normaliseWeightsPresorted(P, M);
}

TEST(NormaliseWeights, PresortedEqualsTheSortOnTiesUnderflowAndRounding) {
  // Against normaliseWeights (std::sort of the (weight, index) pairs): the
  // same weights and the same order, on log-likelihoods with exact repeats,
  // near-repeats that round to equal weights, and many that underflow to 0
  // (long runs of equal weight whose logl order is not their index order);
  // batches of 25 as the filter moves them, and uneven ones.
  std::mt19937 gen(11);
  std::uniform_int_distribution<int> pick(0, 59);
  std::uniform_real_distribution<double> tiny(0.0, 1e-15);
  const int batches[] = {25, 7, 200, 1};
  for (int rep = 0; rep < 200; ++rep) {
    const int M = rep % 3 == 0 ? 200 : 1 + rep % 97;
    Particles P, Q;
    P.resize(M);
    Q.resize(M);
    int kinds[3] = {0, 0, 0};
    for (int i = 0; i < M; ++i) {
      const int k = pick(gen);
      double l;
      if (k < 20) {
        l = -3.0 * k;  // exact repeats
        ++kinds[0];
      } else if (k < 40) {
        l = -1.0 - tiny(gen);  // distinct logl, equal weights once rounded
        ++kinds[1];
      } else {
        l = -1000.0 - 10.0 * k + tiny(gen);  // weight 0
        ++kinds[2];
      }
      P.logl[i] = Q.logl[i] = l;
    }
    weighInBatches(P, M, batches[rep % 4]);
    normaliseWeights(Q, M);
    // Both against eq. 12 written out.
    double maxl = -INFINITY, wsum = 0.0;
    for (int i = 0; i < M; ++i) maxl = std::max(maxl, P.logl[i]);
    std::vector<double> w(M);
    for (int i = 0; i < M; ++i) wsum += (w[i] = std::exp(P.logl[i] - maxl));
    for (int i = 0; i < M; ++i) ASSERT_EQ(Q.weight[i], w[i] / wsum) << "rep " << rep << " i " << i;
    for (int i = 0; i < M; ++i) ASSERT_EQ(P.weight[i], Q.weight[i]) << "rep " << rep << " i " << i;
    ASSERT_EQ(std::vector<int>(P.order.begin(), P.order.begin() + M),
              std::vector<int>(Q.order.begin(), Q.order.begin() + M))
        << "rep " << rep;
    if (M == 200) {
      EXPECT_GT(kinds[2], 50);  // long runs of zeros
      int equal_w_distinct_l = 0;
      for (int k = 0; k + 1 < M; ++k) {
        const int a = Q.order[k], b = Q.order[k + 1];
        equal_w_distinct_l += Q.weight[a] == Q.weight[b] && Q.logl[a] != Q.logl[b];
      }
      EXPECT_GT(equal_w_distinct_l, 30);  // the runs the presorted path re-sorts by index
    }
  }
}

TEST(NormaliseWeights, PresortedWithoutAnOrderIsTheSortsResult) {
  // No strict order (a NaN log-likelihood, or none finite): the same result
  // as normaliseWeights, which sorts what it is given.
  for (int c = 0; c < 3; ++c) {
    const int M = 30;
    Particles P, Q;
    P.resize(M);
    Q.resize(M);
    for (int i = 0; i < M; ++i) P.logl[i] = Q.logl[i] = c == 2 ? -INFINITY : -0.1 * ((i * 7) % 11);
    if (c == 0) P.logl[13] = Q.logl[13] = NAN;
    if (c == 1) P.logl[4] = Q.logl[4] = INFINITY;
    weighInBatches(P, M, 25);
    normaliseWeights(Q, M);
    for (int i = 0; i < M; ++i) EXPECT_TRUE(std::isnan(P.weight[i]) && std::isnan(Q.weight[i])) << c;
    EXPECT_EQ(P.order, Q.order) << c;
  }
  // The check itself: a logl order that is not the weights' (a stale
  // batch order) is caught and sorted.
  const int M = 40;
  Particles P, Q;
  P.resize(M);
  Q.resize(M);
  for (int i = 0; i < M; ++i) P.logl[i] = Q.logl[i] = -0.01 * i;
  sortLoglBatch(P, 0, M);
  std::reverse(P.logl_keys.begin(), P.logl_keys.begin() + M);
  normaliseWeightsPresorted(P, M);
  normaliseWeights(Q, M);
  EXPECT_EQ(P.order, Q.order);
  EXPECT_EQ(P.order[0], 0);
}

TEST(NormaliseWeights, LoglBatchesMergeIntoOneOrder) {
  // Batches sorted by insertion (25) and by std::sort (60, and all 200 at
  // once, as with every particle moved per cycle), with many ties.
  for (int per : {25, 60, 200}) {
    std::mt19937 gen(5);
    std::uniform_int_distribution<int> pick(0, 9);
    const int M = 200;
    Particles P;
    P.resize(M);
    for (int i = 0; i < M; ++i) P.logl[i] = -1.0 * pick(gen);
    for (int b = 0; b < M; b += per) sortLoglBatch(P, b, std::min(M, b + per));
    std::vector<int> ref(M);
    for (int i = 0; i < M; ++i) ref[i] = i;
    std::sort(ref.begin(), ref.end(),
              [&](int a, int b) { return P.logl[a] > P.logl[b] || (P.logl[a] == P.logl[b] && a < b); });
    for (int k = 0; k < M; ++k) {
      ASSERT_EQ(P.logl_keys[k].index, ref[k]) << "batches of " << per << ", " << k;
      ASSERT_EQ(P.logl_keys[k].weight, P.logl[ref[k]]) << "batches of " << per << ", " << k;
    }
  }
}

TEST_F(ResamplerTest, LowVarianceCopiesInProportionToTheWeights) {
  constexpr int M = 10;
  Particles P = row(M);
  for (int i = 0; i < M; ++i) P.logl[i] = -INFINITY;
  P.logl[2] = 0.0;
  P.logl[7] = std::log(4.0);
  normaliseWeights(P, M);
  const Resampler r(surfaces_, structure_, model_.n(), plain());
  r.resample(P, M, ModeSet{}, 1u << 5, rng_, next_);
  EXPECT_EQ(copiesOf(P, 2, M), 2);  // 0.2 M and 0.8 M, exactly: low variance
  EXPECT_EQ(copiesOf(P, 7, M), 8);
}

TEST_F(ResamplerTest, EveryModeKeepsItsMinimumShare) {
  constexpr int M = 100;
  Particles P = row(M);
  for (int i = 0; i < M; ++i) {
    P.logl[i] = i < 50 ? 0.0 : -30.0;  // mode 1 is all but gone from the weights
    P.cluster[i] = i < 50 ? 0 : 1;
  }
  normaliseWeights(P, M);
  Track tracks[2];
  tracks[0].probability = 0.95;
  tracks[1].probability = 0.05;
  const int clusters[2] = {0, 1};
  ResamplerOptions o = plain();
  o.mode_preserving = true;
  o.min_mode_share = 0.15;
  const Resampler r(surfaces_, structure_, model_.n(), o);
  r.resample(P, M, ModeSet{tracks, clusters, 2}, 1u << 2, rng_, next_);
  int from[2] = {0, 0}, injected = 0;
  for (int k = 0; k < M; ++k) {
    if (next_.link[k] != 5) {
      ++injected;
      continue;
    }
    from[next_.point_L[k].x() < 0.0495 ? 0 : 1]++;
  }
  EXPECT_EQ(from[0], 86);  // floor(100 * 0.95 / 1.10)
  EXPECT_EQ(from[1], 13);  // floor(100 * 0.15 / 1.10)
  EXPECT_EQ(injected, 1);  // the rest over the candidate surface (link 2)
}

TEST_F(ResamplerTest, InjectsAShareOverTheCandidateSurfaces) {
  constexpr int M = 40;
  Particles P = row(M);
  normaliseWeights(P, M);
  ResamplerOptions o = plain();
  o.uniform_share = 0.25;
  const Resampler r(surfaces_, structure_, model_.n(), o);
  r.resample(P, M, ModeSet{}, (1u << 2) | (1u << 3), rng_, next_);
  int injected = 0;
  for (int k = 0; k < M; ++k) {
    if (next_.link[k] == 5) continue;
    ++injected;
    EXPECT_TRUE(next_.link[k] == 2 || next_.link[k] == 3);
    SurfacePoint sp;
    ASSERT_TRUE(surfaces_.closestTouchablePoint(next_.link[k], next_.point_L[k], &sp));
    EXPECT_LT((sp.point - next_.point_L[k]).norm(), 1e-9);  // on the touchable surface
  }
  EXPECT_EQ(injected, 10);
  // No candidate surface: the best particle is duplicated.
  EXPECT_EQ(r.drawCandidate(0u, rng_), -1);
  r.resample(P, M, ModeSet{}, 0u, rng_, next_);
  EXPECT_GE(copiesOf(P, P.order[0], M), 10);
}

TEST_F(ResamplerTest, PutsHypothesesOnTheConcurrencyRay) {
  // A mode on the side of link 2 (0-based 1): the ray from the shoulder
  // point O through it meets the touchable surface again on the far side.
  constexpr int M = 100;
  constexpr int kLink = 1;
  Vec3 O;
  ASSERT_TRUE(structure_.concurrencyPoint(kLink, &O));
  SurfacePoint mode;
  ASSERT_TRUE(surfaces_.closestTouchablePoint(kLink, O + Vec3(0.1, 0.0, 0.0), &mode));
  Particles P = row(M);
  for (int i = 0; i < M; ++i) {
    P.link[i] = kLink;
    P.point_L[i] = mode.point;
    P.cluster[i] = 0;
  }
  normaliseWeights(P, M);
  Track track;
  track.link = kLink;
  track.p_L = mode.point;
  track.probability = 1.0;
  const int cluster = 0;
  ResamplerOptions o = plain();
  o.mode_preserving = true;
  o.structure_hypotheses = true;
  o.hypothesis_share = 0.2;
  const Resampler r(surfaces_, structure_, model_.n(), o);
  r.resample(P, M, ModeSet{&track, &cluster, 1}, 1u << kLink, rng_, next_);
  const Vec3 d = (mode.point - O).normalized();
  int on_ray = 0;
  for (int k = 0; k < M; ++k) {
    const Vec3 x = next_.point_L[k] - O;
    if ((next_.point_L[k] - mode.point).norm() > o.cluster_radius && (x - d * d.dot(x)).norm() < 0.01) ++on_ray;
  }
  EXPECT_GE(on_ray, 5);   // half the reserve per hit, minus points the surface moved
  EXPECT_LE(on_ray, 20);  // no more than the reserve
  // Without the option: none.
  o.structure_hypotheses = false;
  const Resampler r0(surfaces_, structure_, model_.n(), o);
  r0.resample(P, M, ModeSet{&track, &cluster, 1}, 0u, rng_, next_);
  for (int k = 0; k < M; ++k) EXPECT_EQ(next_.point_L[k], mode.point);
}

}  // namespace
}  // namespace contact
