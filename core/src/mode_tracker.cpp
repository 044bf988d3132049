#include "contact/mode_tracker.hpp"

#include <algorithm>
#include <cmath>

namespace contact {

double sqrtAtMost(double r) {
  if (!(r >= 0.0) || !std::isfinite(r)) return NAN;
  double x = r * r;
  while (x > 0.0 && std::sqrt(x) > r) x = std::nextafter(x, 0.0);
  while (std::sqrt(std::nextafter(x, INFINITY)) <= r) x = std::nextafter(x, INFINITY);
  return x;
}

ModeTracker::ModeTracker(const ModeTrackerOptions& opts) : opts_(opts), radius2_(sqrtAtMost(opts.cluster_radius)) {
  std::fill(track_cluster_, track_cluster_ + kMaxModes, -1);
  std::fill(cluster_seed_, cluster_seed_ + kMaxClusters, 0);
  std::fill(cluster_score_, cluster_score_ + kMaxClusters, 0.0);
  std::fill(spread_, spread_ + kMaxClusters, 0.0);
  for (Vec3& m : mean_) m.setZero();
}

void ModeTracker::reset() {
  num_tracks_ = 0;
  top_id_ = -1;
  num_clusters_ = 0;
}

void ModeTracker::cluster(Particles& P, int M) {
  // Greedy, heaviest particle first: a particle joins the nearest seed on its
  // link within cluster_radius, or seeds a cluster of its own.
  num_clusters_ = 0;
  if (opts_.single_cluster) {
    for (int i = 0; i < M; ++i) P.cluster[i] = 0;
    cluster_seed_[0] = P.order[0];
    num_clusters_ = 1;
    return;
  }
  // The seeds' links and points beside each other (not through P's arrays).
  int seed_link[kMaxClusters];
  Vec3 seed_point[kMaxClusters];
  for (int k = 0; k < M; ++k) {
    const int i = P.order[k];
    const int link = P.link[i];
    const Vec3 p = P.point_L[i];
    // The nearest seed by distance, the first of equal distances.  Squared
    // distances find the least one without a square root per seed; sqrt is
    // monotone, so the first seed whose distance (rounded sqrt) equals that
    // least distance is the one the distances themselves pick (a square
    // more than 1e-14 above the least one has a larger rounded root).  The
    // first least square is that seed unless an earlier one is that near.
    double d2[kMaxClusters];
    double min2 = INFINITY;
    int first = -1;
    for (int c = 0; c < num_clusters_; ++c) {
      d2[c] = seed_link[c] != link ? INFINITY : (p - seed_point[c]).squaredNorm();
      if (d2[c] < min2) {
        min2 = d2[c];
        first = c;
      }
    }
    // Beyond cluster_radius: the least distance's root against the radius,
    // or (the same test) the least square against radius2_.
    int best = -1;
    bool beyond = true;
    if (first >= 0) {
      best = first;
      beyond = std::isnan(radius2_) ? std::sqrt(min2) > opts_.cluster_radius : min2 > radius2_;
      for (int c = 0; c < first; ++c)
        if (d2[c] - min2 <= 1e-14 * min2 && std::sqrt(d2[c]) == std::sqrt(min2)) {  // only near-ties need roots
          best = c;
          break;
        }
    }
    if ((best < 0 || beyond) && num_clusters_ < kMaxClusters) {
      cluster_seed_[num_clusters_] = i;
      seed_link[num_clusters_] = link;
      seed_point[num_clusters_] = p;
      best = num_clusters_++;
    } else if (best < 0) {
      best = num_clusters_ - 1;
    }
    P.cluster[i] = best;
  }
}

double ModeTracker::score(const Particles& P, int M) {
  // A mode's score is the mean of its best few weights: a profile likelihood
  // that does not depend on how many particles the mode happens to hold, so
  // equally good modes keep equal probabilities.
  // One pass over the particles by weight: each cluster's first three, added
  // in that order (the sums of a pass per cluster, in one).
  double sum[kMaxClusters];
  int cnt[kMaxClusters];
  for (int c = 0; c < num_clusters_; ++c) {
    sum[c] = 0.0;
    cnt[c] = 0;
  }
  int full = 0;
  for (int k = 0; k < M && full < num_clusters_; ++k) {
    const int i = P.order[k];
    const int c = P.cluster[i];
    if (cnt[c] >= 3) continue;
    sum[c] += P.weight[i];
    if (++cnt[c] == 3) ++full;
  }
  double score_total = 0.0;
  for (int c = 0; c < num_clusters_; ++c) {
    cluster_score_[c] = opts_.equal_scores ? 1.0 : sum[c] / std::max(cnt[c], 1);
    score_total += cluster_score_[c];
  }
  return score_total;
}

void ModeTracker::moments(const Particles& P, int M) {
  // Weighted mean and RMS distance from it, per cluster.
  double wc[kMaxClusters];
  for (int c = 0; c < num_clusters_; ++c) {
    mean_[c].setZero();
    wc[c] = 0.0;
    spread_[c] = 0.0;
  }
  for (int i = 0; i < M; ++i) {
    mean_[P.cluster[i]] += P.weight[i] * P.point_L[i];
    wc[P.cluster[i]] += P.weight[i];
  }
  for (int c = 0; c < num_clusters_; ++c) mean_[c] /= std::max(wc[c], 1e-300);
  for (int i = 0; i < M; ++i) spread_[P.cluster[i]] += P.weight[i] * (P.point_L[i] - mean_[P.cluster[i]]).squaredNorm();
  for (int c = 0; c < num_clusters_; ++c) spread_[c] = std::sqrt(spread_[c] / std::max(wc[c], 1e-300));
}

void ModeTracker::match(const Particles& P, int* cluster_track, int* track_match) const {
  // Nearest pairs first, each track and each cluster used once, so a mode
  // keeps its identity (and the hysteresis has something to hold on to).
  struct Pair {
    double d;
    int t, c;
  };
  Pair pairs[kMaxModes * kMaxClusters];
  int np = 0;
  for (int t = 0; t < num_tracks_; ++t)
    for (int c = 0; c < num_clusters_; ++c) {
      if (P.link[cluster_seed_[c]] != tracks_[t].link) continue;
      const double d = (tracks_[t].p_L - mean_[c]).norm();
      if (d < 2.0 * opts_.cluster_radius) pairs[np++] = Pair{d, t, c};
    }
  std::sort(pairs, pairs + np, [](const Pair& a, const Pair& b) {
    return a.d < b.d || (a.d == b.d && (a.t < b.t || (a.t == b.t && a.c < b.c)));
  });
  for (int k = 0; k < np; ++k)
    if (track_match[pairs[k].t] < 0 && cluster_track[pairs[k].c] < 0) {
      track_match[pairs[k].t] = pairs[k].c;
      cluster_track[pairs[k].c] = pairs[k].t;
    }
}

void ModeTracker::finishTrack(Track& tr, int c, const Particles& P, const ModeSurface& surface) const {
  Vec3 p_L, n_L;
  double extent = 0.0;
  // The cluster's seed (its heaviest particle, on the track's link) lies
  // near the mean: its triangle is the query's hint.
  if (surface.project(tr.link, mean_[c], P.triangle[cluster_seed_[c]], &p_L, &n_L, &extent)) {
    tr.p_L = p_L;
    tr.n_L = n_L;
    // Honest extent: the particle cloud can be narrower than the region the
    // data allow (resampling pulls it together); the cost's curvature is not.
    tr.spread = std::max(spread_[c], extent);
  } else {
    tr.p_L = mean_[c];
    tr.n_L = Vec3::UnitZ();
    tr.spread = spread_[c];
  }
}

int ModeTracker::candidates(const Particles& P, double alpha, double alpha_choice, double score_total,
                            const int* cluster_track, const int* track_match, Track* cand, int* cand_cluster) {
  // Matched tracks (updated), unmatched old ones (kept for a grace period,
  // decaying), new clusters (born at their own probability; the hysteresis
  // guards the top).  A candidate fed by a cluster gets its point and spread
  // (finishTrack) only once keepBest has kept it: which are kept depends on
  // the probabilities and identities alone.
  int nc = 0;
  for (int t = 0; t < num_tracks_; ++t) {
    Track tr = tracks_[t];
    const int c = track_match[t];
    if (c >= 0) {
      tr.probability = alpha * (cluster_score_[c] / score_total) + (1.0 - alpha) * tr.probability;
      tr.choice = alpha_choice * (cluster_score_[c] / score_total) + (1.0 - alpha_choice) * tr.choice;
      tr.missed = 0;
    } else {
      tr.probability *= 1.0 - alpha;
      tr.choice *= 1.0 - alpha_choice;
      if (++tr.missed > kMaxMissed) continue;
    }
    cand_cluster[nc] = c;
    cand[nc++] = tr;
  }
  int corder[kMaxClusters];
  for (int c = 0; c < num_clusters_; ++c) corder[c] = c;
  std::sort(corder, corder + num_clusters_, [&](int a, int b) {
    return cluster_score_[a] > cluster_score_[b] || (cluster_score_[a] == cluster_score_[b] && a < b);
  });
  for (int k = 0; k < num_clusters_; ++k) {
    const int c = corder[k];
    if (cluster_track[c] >= 0) continue;
    const double prob = cluster_score_[c] / score_total;
    if (prob < opts_.keep_probability && !(num_tracks_ == 0 && k == 0)) continue;
    Track tr;
    tr.link = P.link[cluster_seed_[c]];
    tr.id = next_id_++;
    tr.probability = prob;
    tr.choice = prob;
    cand_cluster[nc] = c;
    cand[nc++] = tr;
  }
  return nc;
}

void ModeTracker::keepBest(const Track* cand, const int* cand_cluster, int nc) {
  // The most probable kMaxModes, the current top among them.
  int idx[kMaxModes + kMaxClusters];
  for (int k = 0; k < nc; ++k) idx[k] = k;
  std::sort(idx, idx + nc, [&](int a, int b) {
    const bool ta = cand[a].id == top_id_, tb = cand[b].id == top_id_;
    if (ta != tb) return ta;
    return cand[a].probability > cand[b].probability || (cand[a].probability == cand[b].probability && a < b);
  });
  int num_next = 0;
  double ptot = 0.0;
  std::fill(track_cluster_, track_cluster_ + kMaxModes, -1);
  for (int k = 0; k < nc && num_next < kMaxModes; ++k) {
    const Track& tr = cand[idx[k]];
    if (tr.probability < 0.5 * opts_.keep_probability && num_next > 0) continue;
    tracks_[num_next] = tr;
    track_cluster_[num_next] = cand_cluster[idx[k]];
    ptot += tr.probability;
    ++num_next;
  }
  num_tracks_ = num_next;
  double ctot = 0.0;
  for (int t = 0; t < num_tracks_; ++t) ctot += tracks_[t].choice;
  for (int t = 0; t < num_tracks_; ++t) {
    tracks_[t].probability /= std::max(ptot, 1e-300);
    tracks_[t].choice /= std::max(ctot, 1e-300);
  }
}

void ModeTracker::chooseTop(double switch_ratio) {
  // The top changes only when another mode is switch_ratio times more probable.
  int top = -1, best = -1;
  for (int t = 0; t < num_tracks_; ++t) {
    if (tracks_[t].id == top_id_) top = t;
    if (best < 0 || tracks_[t].choice > tracks_[best].choice) best = t;
  }
  if (top < 0 || (best != top && tracks_[best].choice > switch_ratio * tracks_[top].choice)) top = best;
  top_id_ = top >= 0 ? tracks_[top].id : -1;
}

void ModeTracker::update(Particles& P, int M, std::int64_t utime, bool first, const ModeSurface& surface) {
  cluster(P, M);
  const double score_total = score(P, M);
  moments(P, M);
  // Probabilities smoothed with time constant probability_smoothing.
  const double dt = last_utime_ > 0 ? 1e-6 * static_cast<double>(utime - last_utime_) : 0.0;
  last_utime_ = utime;
  if (first) start_utime_ = utime;
  // Early in a contact the published mode is picked with a short smoothing
  // and hysteresis, growing linearly to their settings over settle_time; the
  // probabilities (reported, and behind letting a mode go) keep the full
  // smoothing, so an alternative is not dropped on the first few samples.
  const double age = 1e-6 * static_cast<double>(utime - start_utime_);
  const double grown = opts_.settle_time > 0.0 ? std::min(1.0, age / opts_.settle_time) : 1.0;
  auto weight = [&](double smoothing) {
    return (first || smoothing <= 0.0) ? 1.0 : 1.0 - std::exp(-std::max(dt, 1e-6) / std::max(smoothing, 1e-6));
  };
  const double alpha = weight(opts_.probability_smoothing);
  const double alpha_choice = weight(grown * opts_.probability_smoothing);
  int cluster_track[kMaxClusters];
  std::fill(cluster_track, cluster_track + kMaxClusters, -1);
  int track_match[kMaxModes];
  std::fill(track_match, track_match + kMaxModes, -1);
  match(P, cluster_track, track_match);
  Track cand[kMaxModes + kMaxClusters];
  int cand_cluster[kMaxModes + kMaxClusters];
  const int nc = candidates(P, alpha, alpha_choice, score_total, cluster_track, track_match, cand, cand_cluster);
  keepBest(cand, cand_cluster, nc);
  for (int t = 0; t < num_tracks_; ++t)
    if (track_cluster_[t] >= 0) finishTrack(tracks_[t], track_cluster_[t], P, surface);
  chooseTop(1.0 + grown * (opts_.switch_ratio - 1.0));
}

int ModeTracker::reportOrder(int* idx) const {
  int cnt = 0;
  for (int t = 0; t < num_tracks_; ++t)
    if (tracks_[t].id == top_id_) idx[cnt++] = t;
  for (int t = 0; t < num_tracks_; ++t)
    if (tracks_[t].id != top_id_) idx[cnt++] = t;
  std::sort(idx + std::min(cnt, 1), idx + cnt,
            [&](int a, int b) { return tracks_[a].probability > tracks_[b].probability; });
  return cnt;
}

}  // namespace contact
