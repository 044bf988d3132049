#include "contact/resampler.hpp"

#include <algorithm>
#include <cmath>

namespace contact {
namespace {

constexpr int kMaxHits = 16;

}  // namespace

namespace {

/// Heaviest first, ties by index: a strict total order on (weight, index).
inline bool heavierFirst(const Particles::WeightKey& a, const Particles::WeightKey& b) {
  return a.weight > b.weight || (a.weight == b.weight && a.index < b.index);
}

/// w_i = exp(logl_i - max logl), not yet divided by their sum; returns the
/// sum (NaN if a weight is).
double expWeights(Particles& P, int M) {
  double maxl = -INFINITY;
  for (int i = 0; i < M; ++i) maxl = std::max(maxl, P.logl[i]);
  double wsum = 0.0;
  for (int i = 0; i < M; ++i) {
    P.weight[i] = std::exp(P.logl[i] - maxl);
    wsum += P.weight[i];
  }
  return wsum;
}

/// P.order by sorting the (weight, index) pairs made in index order.
void sortOrder(Particles& P, int M) {
  // Heaviest first, ties by index: a strict total order, so the result is
  // the one order whatever the sort; sorting the (weight, index) pairs
  // themselves is 5x faster than sorting indices that look their weights up.
  Particles::WeightKey* keys = P.sort_keys.data();
  for (int i = 0; i < M; ++i) keys[i] = Particles::WeightKey{P.weight[i], i};
  std::sort(keys, keys + M, heavierFirst);
  for (int i = 0; i < M; ++i) P.order[i] = keys[i].index;
}

}  // namespace

void normaliseWeights(Particles& P, int M) {
  const double wsum = expWeights(P, M);
  for (int i = 0; i < M; ++i) P.weight[i] /= wsum;
  sortOrder(P, M);
}

void normaliseWeightsPresorted(Particles& P, int M) {
  const double wsum = expWeights(P, M);
  if (std::isnan(wsum)) {  // no strict order: exactly what normaliseWeights does
    for (int i = 0; i < M; ++i) P.weight[i] /= wsum;
    sortOrder(P, M);
    return;
  }
  // Along the logl order the weights do not increase (exp and the division
  // are monotone); a run of equal ones (underflow to 0, rounding) goes by
  // index.  Checked on the way: any other outcome takes the sort.
  Particles::WeightKey* keys = P.sort_keys.data();
  const Particles::WeightKey* by_logl = P.logl_keys.data();
  bool increase = false, equal = false;
  for (int k = 0; k < M; ++k) {
    const int i = by_logl[k].index;
    const double w = P.weight[i] / wsum;
    P.weight[i] = w;
    keys[k] = Particles::WeightKey{w, i};
    if (k > 0) {
      increase |= w > keys[k - 1].weight;
      equal |= w == keys[k - 1].weight;
    }
  }
  if (increase) {
    sortOrder(P, M);
    return;
  }
  if (equal)
    for (int k = 0; k < M;) {
      int e = k + 1;
      while (e < M && keys[e].weight == keys[k].weight) ++e;
      if (e - k > 1)
        std::sort(keys + k, keys + e,
                  [](const Particles::WeightKey& a, const Particles::WeightKey& b) { return a.index < b.index; });
      k = e;
    }
  for (int k = 0; k < M; ++k) P.order[k] = keys[k].index;
}

/// Batches up to this size are sorted by insertion.
constexpr int kInsertionBatch = 32;

void sortLoglBatch(Particles& P, int begin, int end) {
  // Highest logl first, ties by index.  Insertion sort and merge: both
  // well-defined whatever the values (a NaN logl only makes the order one
  // that normaliseWeightsPresorted's check rejects).  The keys hold logl
  // where the weights' keys hold weights: the same order, heavierFirst.
  const auto before = heavierFirst;
  Particles::WeightKey* batch = P.merge_keys.data() + begin;
  // A large batch (all particles per cycle) by std::sort, the same order
  // (a strict total order without NaN) in n log n instead of n^2.
  bool nan = false;
  for (int i = begin; i < end && !nan; ++i) nan = std::isnan(P.logl[i]);
  if (end - begin > kInsertionBatch && !nan) {
    for (int i = begin; i < end; ++i) batch[i - begin] = Particles::WeightKey{P.logl[i], i};
    std::sort(batch, batch + (end - begin), before);
  } else {
    for (int i = begin; i < end; ++i) {
      const Particles::WeightKey key{P.logl[i], i};
      int k = i - begin;
      while (k > 0 && before(key, batch[k - 1])) {
        batch[k] = batch[k - 1];
        --k;
      }
      batch[k] = key;
    }
  }
  // Merge from the back into logl_keys: [0, begin) there, the batch in merge_keys.
  Particles::WeightKey* out = P.logl_keys.data();
  int a = begin - 1, b = end - begin - 1;
  for (int k = end - 1; b >= 0; --k) {
    if (a >= 0 && before(batch[b], out[a]))
      out[k] = out[a--];
    else
      out[k] = batch[b--];
  }
}

Resampler::Resampler(const LinkSurfaces& surfaces, const ModelStructure& structure, int num_joints,
                     const ResamplerOptions& opts)
    : surfaces_(surfaces), structure_(structure), num_joints_(num_joints), opts_(opts) {
  for (int b = 0; b < num_joints_ && b < kMaxJoints; ++b) area_[b] = surfaces_.touchableArea(b);
}

int Resampler::drawCandidate(unsigned candidates, Sampler& rng) const {
  double total = 0.0;
  for (int b = 0; b < num_joints_; ++b)
    if ((candidates >> b) & 1u) total += area_[b];
  double u = rng.uniform() * total;
  int last = -1;
  for (int b = 0; b < num_joints_; ++b) {
    if (!((candidates >> b) & 1u) || area_[b] <= 0.0) continue;
    last = b;
    u -= area_[b];
    if (u <= 0.0) return b;
  }
  return last;
}

void Resampler::placeUniform(Particles& next, int i, unsigned candidates, Sampler& rng) const {
  const int b = drawCandidate(candidates, rng);
  if (b < 0) return;
  const double u0 = rng.uniform();
  const double u1 = rng.uniform();
  const double u2 = rng.uniform();
  const SurfacePoint sp = surfaces_.samplePoint(b, u0, u1, u2);
  next.link[i] = b;
  next.point_L[i] = sp.point;
  next.normal_L[i] = sp.normal;
  next.triangle[i] = sp.triangle;
}

void Resampler::placeAround(Particles& next, int i, int link, const Vec3& centre, double stdev, Sampler& rng,
                            int hint) const {
  const double g0 = rng.normal();  // drawn in order: a constructor's arguments are not sequenced
  const double g1 = rng.normal();
  const double g2 = rng.normal();
  const Vec3 x = centre + stdev * Vec3(g0, g1, g2);
  SurfacePoint sp;
  if (!surfaces_.closestTouchablePoint(link, x, hint, &sp)) return;
  next.link[i] = link;
  next.point_L[i] = sp.point;
  next.normal_L[i] = sp.normal;
  next.triangle[i] = sp.triangle;
}

void Resampler::lowVariance(const Particles& cur, int M, int c, int count, Sampler& rng, Particles& next,
                            int* filled) const {
  double tot = 0.0;
  for (int i = 0; i < M; ++i)
    if (c < 0 || cur.cluster[i] == c) tot += cur.weight[i];
  if (tot <= 0.0 || count <= 0) return;
  const double step = tot / count;
  double u = rng.uniform() * step, acc = 0.0;
  int i = 0;
  for (int k = 0; k < count && *filled < M; ++k) {
    const double target = u + k * step;
    while (i < M) {
      if (c < 0 || cur.cluster[i] == c) {
        if (acc + cur.weight[i] >= target) break;
        acc += cur.weight[i];
      }
      ++i;
    }
    if (i >= M) break;
    next.copyPlacement((*filled)++, cur, i);
  }
}

int Resampler::modeShares(const Particles& cur, int M, const ModeSet& modes, Sampler& rng, Particles& next,
                          int* filled) const {
  // Each mode gets at least min_mode_share of what is left after the
  // injected and the hypotheses' shares.
  const int uniform_count = static_cast<int>(std::floor(opts_.uniform_share * M));
  const int reserve = opts_.structure_hypotheses ? static_cast<int>(std::floor(opts_.hypothesis_share * M)) : 0;
  const int budget = M - uniform_count - reserve;
  double share_tot = 0.0;
  double share[kMaxModes];
  for (int t = 0; t < modes.count; ++t) {
    share[t] = std::max(modes.tracks[t].probability, opts_.min_mode_share);
    share_tot += share[t];
  }
  for (int t = 0; t < modes.count; ++t) {
    const int count = static_cast<int>(std::floor(budget * share[t] / share_tot));
    if (modes.clusters[t] >= 0) lowVariance(cur, M, modes.clusters[t], count, rng, next, filled);
  }
  return reserve;
}

void Resampler::hypotheses(int M, const ModeSet& modes, int reserve, Sampler& rng, Particles& next, int* filled) const {
  // Where the line through the concurrency point O and a mode meets the
  // surface again, and no mode is yet.
  for (int t = 0; t < modes.count && reserve > 0; ++t) {
    const int b = modes.tracks[t].link;
    Vec3 O;
    if (!structure_.concurrencyPoint(b, &O)) continue;
    const Vec3 d = modes.tracks[t].p_L - O;
    if (d.norm() < 1e-6) continue;
    LineHit hits[kMaxHits];
    const int nh = surfaces_.intersectLine(b, O, d, hits, kMaxHits);
    for (int h = 0; h < nh && reserve > 0; ++h) {
      if (!surfaces_.touchable(b, hits[h].triangle)) continue;
      bool known = false;
      for (int u = 0; u < modes.count; ++u)
        if (modes.tracks[u].link == b && (modes.tracks[u].p_L - hits[h].point).norm() < opts_.cluster_radius)
          known = true;
      if (known) continue;
      const int count = std::min(reserve, std::max(1, static_cast<int>(opts_.hypothesis_share * M / 2)));
      for (int k = 0; k < count && *filled < M; ++k) {
        placeAround(next, *filled, b, hits[h].point, opts_.motion_std, rng, hits[h].triangle);
        if (next.link[*filled] >= 0) ++*filled;
      }
      reserve -= count;
    }
  }
}

void Resampler::inject(const Particles& cur, int M, unsigned candidates, Sampler& rng, Particles& next,
                       int filled) const {
  // Whatever is left: drawn over the whole candidate surface.
  while (filled < M) {
    next.link[filled] = -1;
    placeUniform(next, filled, candidates, rng);
    if (next.link[filled] < 0) next.copyPlacement(filled, cur, cur.order[0]);  // no surface: the best particle
    ++filled;
  }
}

int Resampler::resample(const Particles& cur, int M, const ModeSet& modes, unsigned candidates, Sampler& rng,
                        Particles& next) const {
  int filled = 0;
  if (!opts_.mode_preserving || modes.count == 0) {
    lowVariance(cur, M, -1, M - static_cast<int>(std::floor(opts_.uniform_share * M)), rng, next, &filled);
  } else {
    const int reserve = modeShares(cur, M, modes, rng, next, &filled);
    hypotheses(M, modes, reserve, rng, next, &filled);
  }
  inject(cur, M, candidates, rng, next, filled);
  return filled;
}

}  // namespace contact
