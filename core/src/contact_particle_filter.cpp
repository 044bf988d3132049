#include "contact/contact_particle_filter.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "contact/stage_profile.hpp"

namespace contact {

namespace {

/// The most proximal candidate link (the isolated one; n if none).
int lowestLink(unsigned candidates, int n) {
  int link = 0;
  while (link < n && !(candidates & (1u << link))) ++link;
  return link;
}

}  // namespace

void widenByMixture(ContactMode* modes, int count, double max_spread) {
  double mixed[kMaxModes];
  count = std::min(count, kMaxModes);
  for (int m = 0; m < count; ++m) {
    const ContactMode& a = modes[m];
    double w = 0.0, acc = 0.0;
    for (int k = 0; k < count; ++k) {
      const ContactMode& b = modes[k];
      if (b.link != a.link || !(b.probability > 0.0)) continue;
      w += b.probability;
      acc += b.probability * (b.spread * b.spread + (b.p_L - a.p_L).squaredNorm());
    }
    mixed[m] = w > 0.0 ? std::min(std::sqrt(acc / w), max_spread) : 0.0;
  }
  for (int m = 0; m < count; ++m) modes[m].spread = std::max(modes[m].spread, mixed[m]);
}

CpfUnitOptions cpfUnitOptions(const CpfConfig& cfg) {
  CpfUnitOptions o;
  o.num_particles = std::max(1, cfg.num_particles);
  o.particles_per_cycle = std::clamp(cfg.particles_per_cycle, 1, o.num_particles);
  o.balanced_batches = cfg.balanced_batches;
  o.init_std = cfg.init_std;
  o.motion_std = cfg.motion_std;
  o.neighbour_links = cfg.neighbour_links;
  o.remeasure_ruled_out = cfg.remeasure_ruled_out;
  o.scale_challenge = cfg.scale_challenge;
  o.mixture_spread = cfg.mixture_spread;
  o.seed = cfg.seed;

  EvidenceOptions& e = o.evidence;
  e.window = cfg.window;
  e.window_samples = cfg.window_samples;
  e.steady_interval = cfg.steady_interval;
  e.steady_tolerance = cfg.steady_tolerance;
  e.meas_scale = cfg.meas_scale;
  e.model_error = cfg.model_error;
  e.force_prior = cfg.force_prior;
  e.push_only = cfg.push_only;
  e.friction_coefficient = cfg.friction_coefficient;
  e.laplace_step = cfg.laplace_step;
  e.max_spread = cfg.max_spread;
  e.force_scale = cfg.force_scale;
  e.force_free = cfg.force_free;
  e.force_drift = cfg.force_drift;
  e.force_frame = cfg.force_frame == "link"   ? ForceFrame::kLink
                  : cfg.force_frame == "auto" ? ForceFrame::kAuto
                                              : ForceFrame::kBase;
  e.forgetting = cfg.forgetting;
  e.forget_threshold = cfg.forget_threshold;
  e.forget_recent = cfg.forget_recent;
  e.forget_spread = cfg.forget_spread;
  e.rolling = cfg.rolling;
  e.lead_window = cfg.force_lead;

  ModeTrackerOptions& m = o.modes;
  m.cluster_radius = cfg.cluster_radius;
  m.keep_probability = cfg.keep_probability;
  m.probability_smoothing = cfg.probability_smoothing;
  m.switch_ratio = cfg.switch_ratio;
  m.settle_time = cfg.settle_time;

  ResamplerOptions& r = o.resampling;
  r.uniform_share = cfg.uniform_share;
  r.mode_preserving = cfg.mode_preserving;
  r.min_mode_share = cfg.min_mode_share;
  r.structure_hypotheses = cfg.structure_hypotheses;
  r.hypothesis_share = cfg.hypothesis_share;
  r.cluster_radius = cfg.cluster_radius;
  r.motion_std = cfg.motion_std;

  if (cfg.paper_mode) {  // the plain filter of the paper
    e.window = 0.0;
    e.push_only = false;
    e.force_scale = false;
    e.force_free = false;
    e.force_drift = false;
    e.force_frame = ForceFrame::kBase;
    e.forgetting = false;
    e.rolling = false;
    e.lead_window = 0.0;
    e.friction_coefficient = 0.0;
    o.neighbour_links = false;
    o.remeasure_ruled_out = false;
    o.scale_challenge = false;
    o.mixture_spread = false;
    r.uniform_share = 0.0;
    r.structure_hypotheses = false;
    r.mode_preserving = false;
    o.balanced_batches = false;
    m.single_cluster = true;
    m.equal_scores = true;
    o.mean_answer = true;
  }
  return o;
}

bool ContactParticleFilter::Surface::project(int link, const Vec3& mean_L, int hint, Vec3* p_L, Vec3* n_L,
                                             double* extent) const {
  SurfacePoint sp;
  if (!surfaces_.closestTouchablePoint(link, mean_L, hint, &sp)) return false;
  *p_L = sp.point;
  *n_L = sp.normal;
  *extent = window_.laplaceSpread(link, sp.point, sp.normal);
  return true;
}

ContactParticleFilter::ContactParticleFilter(const RobotModel& model, const LinkSurfaces& surfaces,
                                             const CpfConfig& cfg)
    : model_(model),
      surfaces_(surfaces),
      cfg_(cfg),
      opts_(cpfUnitOptions(cfg)),
      num_joints_(model.n()),
      structure_(model),
      window_(model.n(), opts_.evidence),
      surface_(surfaces, window_),
      modes_(opts_.modes),
      resampler_(surfaces, structure_, model.n(), opts_.resampling),
      rng_(opts_.seed) {
  cfg_.num_particles = opts_.num_particles;
  cfg_.particles_per_cycle = opts_.particles_per_cycle;
  particles_.resize(opts_.num_particles);
  next_.resize(opts_.num_particles);
  planBatches();
}

void ContactParticleFilter::planBatches() {
  const int M = opts_.num_particles;
  const int ppc = opts_.particles_per_cycle;
  const int nb = (M + ppc - 1) / ppc;  // samples per iteration
  batch_end_.resize(nb);
  slot_.resize(M);
  fresh_.assign(M, 0);
  std::iota(slot_.begin(), slot_.end(), 0);
  for (int c = 0; c < nb; ++c) batch_end_[c] = std::min(M, (c + 1) * ppc);
  if (!opts_.balanced_batches || nb < 2) return;
  // Besides its particles, the sample that resamples does about 0.08 M
  // particles' worth of work (the draws, the hypotheses' rays), the one that
  // ends the iteration 0.08 M + 7 (the weights' order, clustering, the
  // reference's fit): bench_daemon's stages at 50-1000 particles.  Every
  // sample gets the same share of the whole.
  const double resample = 0.08 * M, finish = 0.08 * M + 7.0;
  const double share = (M + resample + finish) / nb;
  std::vector<int> size(nb, 0);
  size[0] = std::clamp(static_cast<int>(std::lround(share - resample)), 1, M - (nb - 1));
  if (nb == 2) {
    size[1] = M - size[0];
  } else {
    size[nb - 1] = std::clamp(static_cast<int>(std::lround(share - finish)), 1, M - size[0] - (nb - 2));
    const int rest = M - size[0] - size[nb - 1], middle = nb - 2;
    for (int c = 1; c <= middle; ++c) size[c] = rest / middle + (c <= rest % middle ? 1 : 0);
  }
  int end = 0;
  for (int c = 0; c < nb; ++c) batch_end_[c] = end += size[c];
  // The generation comes in draw order: modes, then hypotheses, then the
  // injected (their queries land on less visited triangles and links).  Dealt
  // over the samples in proportion to their shares, so that each sample gets
  // its part of every kind: slots ordered by their place within their sample.
  struct Key {
    double at;
    int slot;
  };
  std::vector<Key> keys;
  keys.reserve(M);
  for (int c = 0, begin = 0; c < nb; begin = batch_end_[c++])
    for (int j = 0; j < size[c]; ++j) keys.push_back(Key{(j + 0.5) / size[c], begin + j});
  std::stable_sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) { return a.at < b.at; });
  for (int k = 0; k < M; ++k) slot_[k] = keys[k].slot;
}

void ContactParticleFilter::reset() {
  // The last iteration's resampling still draws (the generator's stream is
  // the same whether the filter goes on or starts again).
  if (resample_due_) resampleDue();
  active_ = false;
  window_.reset();
  num_particles_ = 0;
  batch_ = 0;
  iteration_ = 0;
  challenges_ = 0;
  modes_.reset();
}

void ContactParticleFilter::adopt(int M) {
  // Placement only: the weights stay those of the generation just weighed,
  // for particleWeight().
  for (int k = 0; k < M; ++k) {
    const int i = slot_[k];
    particles_.link[i] = next_.link[k];
    particles_.point_L[i] = next_.point_L[k];
    particles_.normal_L[i] = next_.normal_L[k];
    particles_.triangle[i] = next_.triangle[k];
    fresh_[i] = k >= injected_from_ ? 1 : 0;
  }
}

void ContactParticleFilter::start(const DynamicsWorkspace& ws, const CpfInput& in) {
  reset();
  active_ = true;
  num_particles_ = opts_.num_particles;
  candidates_ = opts_.neighbour_links ? (in.candidates | (1u << in.seed_link)) : (1u << in.seed_link);
  start_link_ = in.seed_link;
  start_p_L_ = in.seed_p_L;
  start_utime_ = in.utime;
  // The prior (eq. 7): around the pseudoinversion point, a share over the candidates.
  // The seed's own surface point: its normal for the first reference, its
  // triangle the hint of the queries around it (the same answers, sooner).
  SurfacePoint sp;
  const bool on_surface = surfaces_.closestTouchablePoint(in.seed_link, in.seed_p_L, &sp);
  const int hint = on_surface ? sp.triangle : -1;
  const int uniform_count = static_cast<int>(std::floor(opts_.resampling.uniform_share * num_particles_));
  for (int i = 0; i < num_particles_; ++i) {
    next_.link[i] = -1;
    if (i < num_particles_ - uniform_count)
      resampler_.placeAround(next_, i, in.seed_link, in.seed_p_L, opts_.init_std, rng_, hint);
    else
      resampler_.placeUniform(next_, i, candidates_, rng_);
    if (next_.link[i] < 0) resampler_.placeAround(next_, i, in.seed_link, in.seed_p_L, opts_.init_std, rng_, hint);
  }
  injected_from_ = num_particles_ - uniform_count;
  adopt(num_particles_);
  for (int i = 0; i < num_particles_; ++i) particles_.weight[i] = 1.0 / num_particles_;
  window_.push(ws, in.utime, *in.r, *in.sigma, in.lag);
  // The first reference for the snapshots' magnitudes: pseudoinversion's
  // point and force.
  const Vec3 n_L = on_surface ? sp.normal : Vec3(Vec3::UnitZ());
  window_.setReference(in.seed_link, in.seed_p_L, n_L, in.seed_f_B, false);
}

void ContactParticleFilter::moveAndWeigh(int i) {
  // Random walk (eq. 9), then back onto the touchable surface.
  Particles& P = particles_;
  const double g0 = rng_.normal();  // drawn in order: a constructor's arguments are not sequenced
  const double g1 = rng_.normal();
  const double g2 = rng_.normal();
  const Vec3 x = P.point_L[i] + opts_.motion_std * Vec3(g0, g1, g2);
  {
    StageTimer timer(Stage::kSurface);
    // The particle's last triangle is the query's hint: a step of motion_std
    // mostly stays on it or a neighbour (the same answer, about 25 % sooner).
    SurfacePoint sp;
    if (surfaces_.closestTouchablePoint(P.link[i], x, P.triangle[i], &sp)) {
      P.point_L[i] = sp.point;
      P.normal_L[i] = sp.normal;
      P.triangle[i] = sp.triangle;
    }
  }
  // Likelihood (eqs. 10-11), as a log.
  StageTimer timer(Stage::kEvaluate);
  P.logl[i] = -0.5 * window_.evaluate(P.link[i], P.point_L[i], P.normal_L[i], &P.force_B[i]);
}

void ContactParticleFilter::meanAnswer() {
  const Particles& P = particles_;
  const int M = num_particles_;
  Vec3 pm = Vec3::Zero(), fm = Vec3::Zero();
  for (int i = 0; i < M; ++i) {
    pm += P.weight[i] * P.point_L[i];
    fm += P.weight[i] * P.force_B[i];
  }
  double sp2 = 0.0;
  for (int i = 0; i < M; ++i) sp2 += P.weight[i] * (P.point_L[i] - pm).squaredNorm();
  answer_.p_L = pm;
  answer_.f_B = fm;
  answer_.spread = std::sqrt(sp2);
  answer_.link = P.link[P.order[0]];
}

namespace {
/// A challenger's cost must be below the published mode's by this (e^5).
constexpr double kChallengeMargin = 10.0;
/// ... and, on the published mode's link, this far from it (m).
constexpr double kChallengeDistance = 0.02;
}  // namespace

bool ContactParticleFilter::scaleChallenge(const Track& tr, double in_use) {
  // The challenger: the iteration's best fresh particle (drawn over the
  // candidate surfaces, not from the published mode) under one shared
  // magnitude, a cost free of the reference the per-snapshot magnitudes
  // were measured against. It takes the reference where
  //  - both it and the published mode are on links drift_min_joints joints
  //    see (on links 1-3 the point is not pinned down by the torques of one
  //    snapshot: a better fit elsewhere is no evidence);
  //  - it is another link's or 2 cm or more away (nearby, the particles
  //    find it by themselves);
  //  - its fit is what the noise leaves (fitBound): while a ramp's
  //    snapshots are in the window one magnitude fits nowhere, and the
  //    least misfit says nothing;
  //  - the published mode misfits beyond that same bound with one shared
  //    magnitude (nothing holds a mode that one magnitude explains), and the
  //    challenger beats it by e^5 both so and with the model in use (its
  //    per-snapshot magnitudes, charged).
  if (!opts_.scale_challenge || !window_.windowed() || !window_.scaledInUse()) return false;
  const int few = window_.options().drift_min_joints - 1;  // links 0..few-1 are seen by fewer joints
  if (tr.link < few) return false;
  // Most of a steady press ends here: the fresh particles are not costed.
  Vec3 f;
  const double published_shared = window_.evaluateShared(tr.link, tr.p_L, tr.n_L, &f);
  if (published_shared <= window_.fitBound(tr.link)) return false;
  const double beat = std::min(in_use + window_.scaleCharge(), published_shared) - kChallengeMargin;
  // The fresh particles' shared costs, at the iteration's end: the
  // statistics the published mode's costs are of.
  const Particles& P = particles_;
  int best = -1;
  double cost = 0.0;
  Vec3 f_best = Vec3::Zero();
  for (int i = 0; i < num_particles_; ++i) {
    if (!fresh_[i] || P.link[i] < few) continue;
    const double c = window_.evaluateShared(P.link[i], P.point_L[i], P.normal_L[i], &f);
    if (best < 0 || c < cost) {
      best = i;
      cost = c;
      f_best = f;
    }
  }
  if (best < 0) return false;
  const int link = P.link[best];
  const Vec3 p_L = P.point_L[best], n_L = P.normal_L[best];
  if (link == tr.link && (p_L - tr.p_L).norm() < kChallengeDistance) return false;
  if (cost > window_.fitBound(link) || cost >= beat) return false;
  // The magnitudes measured again against the challenger, which then takes
  // the reference (and the model's choice) this iteration; the particles
  // weigh the next one in its unit.
  window_.setReference(link, p_L, n_L, f_best, false);
  window_.remeasure();
  window_.evaluate(link, p_L, n_L, &f);
  window_.setReference(link, p_L, n_L, f, true);
  ++challenges_;
  return true;
}

void ContactParticleFilter::finishIteration(const CpfInput& in) {
  const int M = num_particles_;
  {
    StageTimer timer(Stage::kWeights);
    normaliseWeightsPresorted(particles_, M);  // eq. 12, from the batches' logl order
  }
  {
    StageTimer timer(Stage::kModes);
    modes_.update(particles_, M, in.utime, iteration_ == 0, surface_);
  }
  if (!opts_.mean_answer) {
    // The published mode is the window's new reference (magnitudes,
    // forgetting, the force's frame).
    StageTimer timer(Stage::kReference);
    int idx[kMaxModes];
    if (modes_.reportOrder(idx) > 0) {
      // The track's normal is that of the triangle its point was projected
      // on (ModeSurface::project): no second closest-point query.
      const Track& tr = modes_.track(idx[0]);
      const Vec3& n_L = tr.n_L;
      Vec3 f_B;
      const int prev = window_.referenceLink();
      double in_use = window_.evaluate(tr.link, tr.p_L, n_L, &f_B);
      // The snapshots' magnitudes were measured against the reference of
      // their moment. When the reference leaves a link the residual has
      // since ruled out (a joint beyond it sees the force: the distal
      // joints' torques rise last), they are in that impossible reference's
      // unit and the live sample in the new one's, and the per-snapshot
      // magnitudes explain nothing anywhere: measured again against the new
      // reference, all in one unit, before the window picks its model and
      // forgets by them.
      if (opts_.remeasure_ruled_out && prev >= 0 && tr.link != prev && in.candidates != 0 &&
          prev < lowestLink(in.candidates, num_joints_)) {
        window_.setReference(tr.link, tr.p_L, n_L, f_B, false);
        window_.remeasure();
        in_use = window_.evaluate(tr.link, tr.p_L, n_L, &f_B);
      }
      if (in.candidates != 0) window_.setIsolatedLink(lowestLink(in.candidates, num_joints_));
      if (!scaleChallenge(tr, in_use)) window_.setReference(tr.link, tr.p_L, n_L, f_B, true);
    }
  }
  if (opts_.neighbour_links) candidates_ |= in.candidates;
  if (opts_.mean_answer) meanAnswer();  // from the weighed generation
  // Resampling waits for the next cycle (resampleDue, before anything else
  // draws): this cycle's outputs come from the weighed generation alone.
  resample_due_ = true;
  ++iteration_;
}

void ContactParticleFilter::resampleDue() {
  StageTimer timer(Stage::kResample);
  resample_due_ = false;
  const ModeSet modes{modes_.tracks(), modes_.trackClusters(), modes_.numTracks()};
  injected_from_ = resampler_.resample(particles_, num_particles_, modes, candidates_, rng_, next_);  // eq. 12
  adopt(num_particles_);
}

void ContactParticleFilter::fillMode(const DynamicsWorkspace& ws, const CpfInput& in, int link, const Vec3& p_L,
                                     const Vec3* n_L, double probability, double spread, const Vec3* f_B,
                                     ContactMode& m) const {
  m.link = link;
  m.p_L = p_L;
  m.p_B = ws.T_B_L[link] * p_L;
  if (f_B) {
    m.f_B = *f_B;
  } else {
    Vec3 n = Vec3::UnitZ();
    SurfacePoint sp;
    if (n_L)
      n = *n_L;
    else if (surfaces_.closestTouchablePoint(link, p_L, &sp))
      n = sp.normal;
    window_.evaluate(link, p_L, n, &m.f_B);
    m.f_B = window_.liveForce(link, p_L, m.f_B);
  }
  m.probability = probability;
  m.spread = spread;
  Mat3N J;
  pointJacobian(model_, ws, link, m.p_B, J);
  m.fit_error = (*in.r - J.transpose() * m.f_B).norm();
}

void ContactParticleFilter::report(const DynamicsWorkspace& ws, const CpfInput& in, CpfOutput& out) {
  StageTimer timer(Stage::kReport);
  out.active = active_;
  out.iteration = iteration_;
  out.num_modes = 0;
  if (!out.active) return;
  if (iteration_ == 0) {
    // Until the first iteration completes the posterior is the prior around
    // the pseudoinversion point (eq. 7) the particles were drawn from.
    fillMode(ws, in, start_link_, start_p_L_, nullptr, 1.0, opts_.init_std, nullptr, out.modes[out.num_modes++]);
  } else if (opts_.mean_answer) {
    fillMode(ws, in, answer_.link, answer_.p_L, nullptr, 1.0, answer_.spread, &answer_.f_B, out.modes[out.num_modes++]);
  } else {
    int idx[kMaxModes];
    const int cnt = modes_.reportOrder(idx);
    for (int k = 0; k < cnt; ++k) {
      const Track& tr = modes_.track(idx[k]);
      fillMode(ws, in, tr.link, tr.p_L, &tr.n_L, tr.probability, tr.spread, nullptr, out.modes[out.num_modes++]);
    }
    if (opts_.mixture_spread) widenByMixture(out.modes, out.num_modes, opts_.evidence.max_spread);
  }
}

void ContactParticleFilter::step(const DynamicsWorkspace& ws, const CpfInput& in, CpfOutput& out) {
  // The iteration that ended last cycle: its next generation, drawn with the
  // candidates and modes it ended with (the same draws, one cycle later).
  if (resample_due_) resampleDue();
  if (!active_) {
    if (!in.have_seed || in.seed_link < 0) {
      out = CpfOutput();
      return;
    }
    start(ws, in);
  } else {
    // Re-isolation. With particles on one link only, follow pseudoinversion
    // when it has settled on another link. With particles on the candidate
    // links, follow it at a push's onset when it has settled on a link
    // beyond the one the filter started on and that link is the answer:
    // the residual names a joint beyond the start link (the distal joints'
    // torques rise last, so the first samples isolate too proximal a link,
    // and pseudoinversion's point on it explains them well enough that the
    // particles would stay), or pseudoinversion's point there is a point
    // force on the line of action that explains r (e.g. a push on the
    // flange's face along the last axis, where the wrist behind it explains
    // r as well). A rank-deficient link's pseudoinversion point is no such
    // evidence and is left to the particles.
    bool moved = false;
    int need = kReisolateSamples;
    if (!opts_.neighbour_links) {
      moved = in.have_seed && in.seed_link != start_link_;
    } else {
      const int isolated = lowestLink(in.candidates, num_joints_);
      moved = in.have_seed && in.seed_link > start_link_ && in.utime - start_utime_ <= kOnsetUs &&
              (isolated > start_link_ || in.seed_exact);
      need = kOnsetSamples;
    }
    reisolate_count_ = moved ? reisolate_count_ + 1 : 0;
    if (reisolate_count_ >= need) {
      reisolate_count_ = 0;
      start(ws, in);
    } else {
      StageTimer timer(Stage::kWindow);
      window_.push(ws, in.utime, *in.r, *in.sigma, in.lag);
    }
  }
  if (opts_.neighbour_links) candidates_ |= in.candidates;
  const int begin = batch_ > 0 ? batch_end_[batch_ - 1] : 0, end = batch_end_[batch_++];
  for (int i = begin; i < end; ++i) moveAndWeigh(i);
  {
    // The iteration's logl order so far (the iteration end's weights are
    // then put in order in one pass).
    StageTimer timer(Stage::kWeights);
    sortLoglBatch(particles_, begin, end);
  }
  if (end >= num_particles_) {
    finishIteration(in);
    batch_ = 0;
  }
  report(ws, in, out);
}

}  // namespace contact
