// The mode tracker on its own: clusters, scores, identities over
// iterations, and the top mode's hysteresis, on hand-made particle clouds.
#include "contact/mode_tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "contact/resampler.hpp"

namespace contact {
namespace {

/// The surface: every mean lies on it, the data allow no extent beyond the cloud.
class FlatSurface final : public ModeSurface {
 public:
  bool project(int, const Vec3& mean_L, Vec3* p_L, Vec3* n_L, double* extent) const override {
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
