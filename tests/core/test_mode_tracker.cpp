// The mode tracker on its own: clusters, scores, identities over
// iterations, and the top mode's hysteresis, on hand-made particle clouds.
#include "contact/mode_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "contact/resampler.hpp"

namespace contact {
namespace {

/// The surface: every mean lies on it, the data allow no extent beyond the cloud.
class FlatSurface final : public ModeSurface {
 public:
  bool project(int, const Vec3& mean_L, int, Vec3* p_L, Vec3* n_L, double* extent) const override {
    *p_L = mean_L;
    *n_L = Vec3::UnitZ();
    *extent = 0.0;
    return true;
  }
};

constexpr int kM = 20;
const Vec3 kA(0.0, 0.0, 0.0);
const Vec3 kB(0.1, 0.0, 0.0);

/// Ten particles around A and ten around B on link 5; A's log-likelihoods
/// are 0, B's log(ratio): B is `ratio` times as likely as A.
Particles twoModes(double ratio) {
  Particles P;
  P.resize(kM);
  for (int i = 0; i < kM; ++i) {
    const bool a = i < kM / 2;
    P.link[i] = 5;
    P.point_L[i] = (a ? kA : kB) + Vec3(0.001 * (i % 5), 0.001 * (i % 3), 0.0);
    P.logl[i] = a ? 0.0 : std::log(ratio);
  }
  normaliseWeights(P, kM);
  return P;
}

ModeTrackerOptions options() {
  ModeTrackerOptions o;
  o.probability_smoothing = 0.0;  // probabilities from this iteration alone
  return o;
}

TEST(ModeTracker, ClustersAndScoresTwoModes) {
  ModeTracker t(options());
  Particles P = twoModes(0.5);
  t.update(P, kM, 1000, true, FlatSurface());
  EXPECT_EQ(t.numClusters(), 2);
  EXPECT_NE(P.cluster[0], P.cluster[kM - 1]);
  for (int i = 0; i < kM; ++i) EXPECT_EQ(P.cluster[i], i < kM / 2 ? P.cluster[0] : P.cluster[kM - 1]);
  ASSERT_EQ(t.numTracks(), 2);
  int idx[kMaxModes];
  ASSERT_EQ(t.reportOrder(idx), 2);
  const Track& top = t.track(idx[0]);
  EXPECT_EQ(top.id, t.topId());
  EXPECT_LT((top.p_L - kA).norm(), 0.01);
  EXPECT_NEAR(top.probability, 2.0 / 3.0, 1e-12);  // scores 1 : 0.5 (mean of the best three weights)
  EXPECT_NEAR(t.track(idx[1]).probability, 1.0 / 3.0, 1e-12);
  EXPECT_GT(top.spread, 0.0);
  EXPECT_LT(top.spread, 0.01);
  // The clusters feed the tracks they describe.
  EXPECT_EQ(t.trackClusters()[idx[0]], P.cluster[0]);
}

/// The clustering and scores as they were written first (a norm per seed,
/// a pass over the particles per cluster), the reference for the faster ones.
void referenceClusters(const Particles& P, int M, double radius, std::vector<int>* cluster,
                       std::vector<double>* score) {
  std::vector<int> seed;
  cluster->assign(M, -1);
  for (int k = 0; k < M; ++k) {
    const int i = P.order[k];
    int best = -1;
    double bestd = INFINITY;
    for (int c = 0; c < static_cast<int>(seed.size()); ++c) {
      if (P.link[seed[c]] != P.link[i]) continue;
      const double d = (P.point_L[i] - P.point_L[seed[c]]).norm();
      if (d < bestd) {
        bestd = d;
        best = c;
      }
    }
    if ((best < 0 || bestd > radius) && static_cast<int>(seed.size()) < kMaxClusters) {
      seed.push_back(i);
      best = static_cast<int>(seed.size()) - 1;
    } else if (best < 0) {
      best = static_cast<int>(seed.size()) - 1;
    }
    (*cluster)[i] = best;
  }
  score->assign(seed.size(), 0.0);
  for (int c = 0; c < static_cast<int>(seed.size()); ++c) {
    double sum = 0.0;
    int cnt = 0;
    for (int k = 0; k < M && cnt < 3; ++k)
      if ((*cluster)[P.order[k]] == c) {
        sum += P.weight[P.order[k]];
        ++cnt;
      }
    (*score)[c] = sum / std::max(cnt, 1);
  }
}

TEST(ModeTracker, ClustersAndScoresAreTheReferenceOnesTiesIncluded) {
  // Random clouds on two links with many exact ties: points on a 5 mm grid
  // (equal distances to two seeds), repeated points, equal weights, more
  // clusters than kMaxClusters; the tracker's clusters and scores must be the
  // reference's exactly.
  std::mt19937 gen(17);
  std::uniform_int_distribution<int> grid(-12, 12), lw(0, 5), coin(0, 1);
  int capped = 0;
  for (int rep = 0; rep < 200; ++rep) {
    const int M = 200;
    Particles P;
    P.resize(M);
    for (int i = 0; i < M; ++i) {
      P.link[i] = 4 + coin(gen);
      P.point_L[i] = 0.005 * Vec3(grid(gen), grid(gen), rep % 2 == 0 ? 0 : grid(gen));
      P.logl[i] = -1.0 * lw(gen);
    }
    normaliseWeights(P, M);
    ModeTrackerOptions o = options();
    o.cluster_radius = rep % 3 == 0 ? 0.01 : 0.045;  // 0.01: exactly two grid steps, and many clusters
    ModeTracker t(o);
    t.update(P, M, 1000, true, FlatSurface());
    std::vector<int> ref_cluster;
    std::vector<double> ref_score;
    referenceClusters(P, M, o.cluster_radius, &ref_cluster, &ref_score);
    ASSERT_EQ(t.numClusters(), static_cast<int>(ref_score.size())) << "rep " << rep;
    for (int i = 0; i < M; ++i) ASSERT_EQ(P.cluster[i], ref_cluster[i]) << "rep " << rep << " particle " << i;
    for (int c = 0; c < t.numClusters(); ++c) ASSERT_EQ(t.clusterScore(c), ref_score[c]) << "rep " << rep;
    capped += t.numClusters() == kMaxClusters;
  }
  EXPECT_GT(capped, 20);  // the kMaxClusters cap was reached in some clouds
}

TEST(ModeTracker, KeepsIdentitiesAndHoldsTheTopWithHysteresis) {
  ModeTracker t(options());  // switch_ratio 1.5
  Particles P = twoModes(0.5);
  t.update(P, kM, 1000, true, FlatSurface());
  int idx[kMaxModes];
  t.reportOrder(idx);
  const int id_a = t.track(idx[0]).id, id_b = t.track(idx[1]).id;
  // B becomes 1.2 times as likely: not enough to take the top.
  P = twoModes(1.2);
  t.update(P, kM, 2000, false, FlatSurface());
  ASSERT_EQ(t.numTracks(), 2);
  EXPECT_EQ(t.topId(), id_a);
  t.reportOrder(idx);
  EXPECT_EQ(t.track(idx[0]).id, id_a);  // the top is reported first even when less probable
  EXPECT_EQ(t.track(idx[1]).id, id_b);
  EXPECT_LT(t.track(idx[0]).probability, t.track(idx[1]).probability);
  // Three times as likely: it does.
  P = twoModes(3.0);
  t.update(P, kM, 3000, false, FlatSurface());
  EXPECT_EQ(t.topId(), id_b);
}

TEST(ModeTracker, EarlyInAContactTheTopFollowsTheEvidenceFaster) {
  // Smoothing 0.1 s and hysteresis 1.5 as shipped; B turns twice as likely
  // as A 8 ms into the contact (iterations every 8 ms).  With settle_time the
  // top follows within the first iterations; without it the smoothed
  // probabilities hold A for longer than a tap lasts.  The probabilities that are
  // reported (and let a mode go) keep the full smoothing either way.
  auto run = [](double settle, int* first_b, double* p_b) {
    ModeTrackerOptions o;
    o.probability_smoothing = 0.1;
    o.switch_ratio = 1.5;
    o.settle_time = settle;
    ModeTracker t(o);
    Particles P = twoModes(0.5);
    t.update(P, kM, 1000, true, FlatSurface());
    int idx[kMaxModes];
    t.reportOrder(idx);
    const int id_b = t.track(idx[1]).id;
    *first_b = -1;
    for (int k = 1; k <= 50; ++k) {
      P = twoModes(2.0);
      t.update(P, kM, 1000 + 8000 * k, false, FlatSurface());
      if (*first_b < 0 && t.topId() == id_b) *first_b = k;
    }
    for (int i = 0; i < t.numTracks(); ++i)
      if (t.track(i).id == id_b) *p_b = t.track(i).probability;
  };
  int fast = 0, slow = 0;
  double p_fast = 0.0, p_slow = 0.0;
  run(0.3, &fast, &p_fast);
  run(0.0, &slow, &p_slow);
  ASSERT_GT(fast, 0);
  ASSERT_GT(slow, 0);
  EXPECT_LE(fast, 2);                  // within 16 ms
  EXPECT_GE(slow, 15);                 // after 120 ms or more
  EXPECT_NEAR(p_fast, p_slow, 1e-12);  // the same reported probabilities
}

TEST(ModeTracker, AnUnmatchedTrackDecaysAndIsLetGo) {
  ModeTrackerOptions o;
  o.probability_smoothing = 0.1;
  ModeTracker t(o);
  Particles P = twoModes(1.0);
  t.update(P, kM, 1000, true, FlatSurface());
  ASSERT_EQ(t.numTracks(), 2);
  // All particles around A from now on: B's track is unmatched.
  for (int i = kM / 2; i < kM; ++i) P.point_L[i] = P.point_L[i - kM / 2];
  for (int k = 1; k <= 10; ++k) {
    t.update(P, kM, 1000 + 100000 * k, false, FlatSurface());  // 0.1 s apart
    if (t.numTracks() == 1) break;
  }
  ASSERT_EQ(t.numTracks(), 1);  // decayed below keep_probability / 2
  EXPECT_LT((t.track(0).p_L - kA).norm(), 0.01);
  EXPECT_NEAR(t.track(0).probability, 1.0, 1e-12);
}

TEST(ModeTracker, ThePlainFilterHasOneCluster) {
  ModeTrackerOptions o = options();
  o.single_cluster = true;
  o.equal_scores = true;
  ModeTracker t(o);
  Particles P = twoModes(0.5);
  t.update(P, kM, 1000, true, FlatSurface());
  EXPECT_EQ(t.numClusters(), 1);
  EXPECT_EQ(t.clusterScore(0), 1.0);
  for (int i = 0; i < kM; ++i) EXPECT_EQ(P.cluster[i], 0);
  ASSERT_EQ(t.numTracks(), 1);
  EXPECT_EQ(t.track(0).probability, 1.0);
}

TEST(ModeTracker, ResetForgetsTheTracksButNotTheIdentities) {
  ModeTracker t(options());
  Particles P = twoModes(0.5);
  t.update(P, kM, 1000, true, FlatSurface());
  const int last = std::max(t.track(0).id, t.track(1).id);
  t.reset();
  EXPECT_EQ(t.numTracks(), 0);
  EXPECT_EQ(t.topId(), -1);
  t.update(P, kM, 2000, true, FlatSurface());
  for (int k = 0; k < t.numTracks(); ++k) EXPECT_GT(t.track(k).id, last);
}

}  // namespace
}  // namespace contact

namespace contact {
namespace {

TEST(SqrtAtMost, IsTheLastSquareWhoseRootStaysWithinTheRadius) {
  // cluster() compares squares with it instead of taking each root: the
  // same test exactly when sqrt(x) <= r for x <= T and sqrt(x) > r just above.
  std::mt19937 gen(17);
  std::uniform_real_distribution<double> mant(1.0, 2.0);
  std::uniform_int_distribution<int> expo(-40, 40);
  std::vector<double> rs = {0.0, 0.045, 0.1, 1.0, 2.0, 1e-300, 1e200, std::numeric_limits<double>::max()};
  for (int k = 0; k < 20000; ++k) rs.push_back(std::ldexp(mant(gen), expo(gen)));
  for (double r : rs) {
    const double T = sqrtAtMost(r);
    ASSERT_LE(std::sqrt(T), r) << r;
    ASSERT_GT(std::sqrt(std::nextafter(T, INFINITY)), r) << r;
    // A few squares about r^2 on either side, by the roots themselves.
    double x = std::nextafter(T, 0.0);
    for (int s = 0; s < 4; ++s, x = std::nextafter(x, INFINITY)) ASSERT_EQ(std::sqrt(x) > r, x > T) << r;
  }
  EXPECT_TRUE(std::isnan(sqrtAtMost(-1.0)));
  EXPECT_TRUE(std::isnan(sqrtAtMost(NAN)));
  EXPECT_TRUE(std::isnan(sqrtAtMost(INFINITY)));
}

}  // namespace
}  // namespace contact
