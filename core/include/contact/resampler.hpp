#pragma once
/// \file resampler.hpp
/// Eq. 12 of the paper in one place: the particles' weights from their
/// log-likelihoods (normaliseWeights) and the next generation drawn from them
/// (Resampler::resample).  Beyond the paper, by option: resampling within
/// modes, each keeping a minimum share; particles put where the model's
/// structure makes the point unidentifiable (the concurrent-axes ray); a
/// share injected uniformly over the candidate surfaces.

#include "contact/mesh_surface.hpp"
#include "contact/mode_tracker.hpp"
#include "contact/model_structure.hpp"
#include "contact/particles.hpp"
#include "contact/sampler.hpp"

namespace contact {

/// Settings of the resampler (see CpfConfig for their meaning).
struct ResamplerOptions {
  double uniform_share = 0.05;       ///< share re-drawn over the candidate surfaces
  bool mode_preserving = true;       ///< resample within modes
  double min_mode_share = 0.15;      ///< share every kept mode gets at least
  bool structure_hypotheses = true;  ///< seed the concurrent-axes ray's surface points
  double hypothesis_share = 0.15;    ///< share reserved for such hypotheses
  double cluster_radius = 0.045;     ///< m; a hypothesis this near a mode is known already
  double motion_std = 0.002;         ///< m, spread of the particles put on a hypothesis
};

/// Eq. 12: w_i = exp(logl_i - max logl) / sum, and P.order = indices by
/// weight, heaviest first (ties by index).
void normaliseWeights(Particles& P, int M);
/// The same result, from P.logl_keys holding all M particles by logl
/// (sortLoglBatch over the iteration's batches): the weights are a
/// non-increasing function of logl, so that order needs only its runs of
/// equal weights put by index (checked; else the sort of normaliseWeights).
void normaliseWeightsPresorted(Particles& P, int M);
/// Particles [begin, end) just weighed into P.logl_keys, which holds
/// [0, begin) by logl (highest first, ties by index): afterwards [0, end).
void sortLoglBatch(Particles& P, int begin, int end);

/// The modes the resampler keeps: tracks and the cluster feeding each (-1: none).
struct ModeSet {
  const Track* tracks = nullptr;
  const int* clusters = nullptr;
  int count = 0;
};

class Resampler {
 public:
  Resampler(const LinkSurfaces& surfaces, const ModelStructure& structure, int num_joints,
            const ResamplerOptions& opts);

  /// The next generation of M particles (placement only) from cur's weights
  /// (and cur.cluster when resampling within modes). Returns the first of
  /// the particles drawn over the whole candidate surface (inject): they
  /// are next[first..M).
  int resample(const Particles& cur, int M, const ModeSet& modes, unsigned candidates, Sampler& rng,
               Particles& next) const;

  /// A candidate link with probability proportional to its touchable area (-1: none).
  int drawCandidate(unsigned candidates, Sampler& rng) const;
  /// next[i] := an area-uniform point on a candidate link (unchanged if none).
  void placeUniform(Particles& next, int i, unsigned candidates, Sampler& rng) const;
  /// next[i] := the touchable point nearest centre + N(0, stdev^2 I) on link (unchanged if none).
  /// hint: a triangle near centre, for the closest-point query (the same answer, sooner).
  void placeAround(Particles& next, int i, int link, const Vec3& centre, double stdev, Sampler& rng,
                   int hint = -1) const;

  const ResamplerOptions& options() const { return opts_; }

 private:
  /// Low-variance resampling of `count` particles among the members of
  /// cluster c (all particles when c < 0) into next[*filled...].
  void lowVariance(const Particles& cur, int M, int c, int count, Sampler& rng, Particles& next, int* filled) const;
  /// Mode-preserving shares; returns the count reserved for hypotheses.
  int modeShares(const Particles& cur, int M, const ModeSet& modes, Sampler& rng, Particles& next, int* filled) const;
  void hypotheses(int M, const ModeSet& modes, int reserve, Sampler& rng, Particles& next, int* filled) const;
  void inject(const Particles& cur, int M, unsigned candidates, Sampler& rng, Particles& next, int filled) const;

  const LinkSurfaces& surfaces_;
  const ModelStructure& structure_;
  int num_joints_ = 0;
  double area_[kMaxJoints] = {};  ///< touchable area per link (fixed), m^2
  ResamplerOptions opts_;
};

}  // namespace contact
