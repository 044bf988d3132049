#include "contactd/pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace contactd {
namespace {

// Longest status state string ("waiting", "running", "gap", "stopping", or
// whatever a caller passes, cut to this length), so its buffer fits every state.
constexpr std::size_t kMaxStateLength = 15;

template <typename Msg>
std::vector<std::uint8_t> bufferFor(const Msg& msg) {
  return std::vector<std::uint8_t>(static_cast<std::size_t>(msg.getEncodedSize()));
}

}  // namespace

InputSpec makeInputSpec(const DaemonConfig& cfg) {
  const contact::RobotModel& m = *cfg.model;
  InputSpec spec;
  spec.num_joints = m.n();
  spec.sign = cfg.mapping.sign;
  spec.offset = cfg.mapping.offset;
  spec.torque_offset =
      cfg.mapping.torque_offset.size() == m.n() ? cfg.mapping.torque_offset : contact::VecN::Zero(m.n());
  spec.lower.resize(m.n());
  spec.upper.resize(m.n());
  for (int i = 0; i < m.n(); ++i) {
    spec.lower[i] = m.links[static_cast<std::size_t>(i)].lower;
    spec.upper[i] = m.links[static_cast<std::size_t>(i)].upper;
  }
  spec.limit_margin = cfg.input.limit_margin;
  spec.max_velocity = cfg.input.max_velocity;
  spec.max_torque = cfg.input.max_torque;
  spec.require_source = cfg.input.require_source;
  if (!cfg.input.auth_key.empty()) spec.auth = MessageAuthenticator(cfg.input.auth_key, cfg.channels.joint_state);
  return spec;
}

Pipeline::Pipeline(const DaemonConfig& cfg, Sink& sink, const PipelineOptions& options)
    : cfg_(cfg),
      sink_(sink),
      options_(options),
      num_joints_(cfg.model->n()),
      estimator_(*cfg.model, *cfg.surfaces, cfg.estimator),
      spec_(makeInputSpec(cfg)),
      gate_(std::llround(cfg.estimator.max_gap * 1e6), std::llround(cfg.input.max_lead * 1e6),
            cfg.input.timeline_confirm),
      authenticated_(spec_.auth.enabled()) {
  namespace ce = contact_estimation;
  const int n = num_joints_;
  parsed_.resize(n);
  out_.residual.setZero(n);
  out_.threshold.setZero(n);
  out_.sigma.setZero(n);

  // Link names are assigned every cycle; give every string the capacity of
  // the longest one now so that those assignments never allocate.
  std::string longest_name;
  for (const auto& b : cfg.model->links)
    if (b.link_name.size() > longest_name.size()) longest_name = b.link_name;

  residual_msg_.utime = 0;
  residual_msg_.num_joints = n;
  residual_msg_.residual.assign(n, 0.0);
  residual_msg_.threshold.assign(n, 0.0);
  residual_msg_.in_contact = 0;
  residual_msg_.link_index = 0;
  residual_buf_ = bufferFor(residual_msg_);

  ce::contact_point_t blank;
  blank.link_index = 0;
  blank.link_name = longest_name;
  for (int k = 0; k < 3; ++k) blank.point_link[k] = blank.point_base[k] = blank.force_base[k] = 0.0;
  blank.probability = 0.0;
  blank.spread = 0.0;
  // The vectors keep their size (the capacity); the count fields say how
  // many elements are encoded.
  for (ce::contact_estimate_t* m : {&pinv_msg_, &cpf_msg_}) {
    m->utime = 0;
    m->fit_error = 0.0;
    m->condition_number = 0.0;
  }
  pinv_msg_.method = ce::contact_estimate_t::METHOD_PSEUDOINVERSE;
  pinv_msg_.contacts.assign(1, blank);
  pinv_msg_.num_contacts = 1;
  pinv_msg_.num_alternatives = 0;
  pinv_buf_ = bufferFor(pinv_msg_);
  cpf_msg_.method = ce::contact_estimate_t::METHOD_PARTICLE_FILTER;
  cpf_msg_.contacts.assign(1, blank);
  cpf_msg_.alternatives.assign(contact::kMaxModes - 1, blank);
  cpf_msg_.num_contacts = 1;
  cpf_msg_.num_alternatives = contact::kMaxModes - 1;
  cpf_buf_ = bufferFor(cpf_msg_);

  const int max_particles = std::max(cfg.estimator.cpf.num_particles, 0);
  particles_msg_.utime = 0;
  particles_msg_.link_index = 0;
  particles_msg_.num_particles = max_particles;
  particles_msg_.point_link.assign(max_particles, std::vector<double>(3, 0.0));
  particles_msg_.weight.assign(max_particles, 0.0);
  particles_buf_ = bufferFor(particles_msg_);

  status_msg_.utime = 0;
  status_msg_.received = status_msg_.accepted = status_msg_.resets = 0;
  status_msg_.timelines = status_msg_.source_id = status_msg_.source_changes = status_msg_.sequence_gaps = 0;
  status_msg_.authenticated = 0;
  status_msg_.num_reasons = kNumRejectReasons;
  status_msg_.reject_reason.clear();
  for (int i = 0; i < kNumRejectReasons; ++i)
    status_msg_.reject_reason.emplace_back(rejectReasonName(static_cast<RejectReason>(i)));
  status_msg_.rejected.assign(kNumRejectReasons, 0);
  status_msg_.in_contact = 0;
  status_msg_.link_index = 0;
  status_msg_.filter_active = 0;
  status_msg_.num_particles = 0;
  status_msg_.cycle_us_p50 = status_msg_.cycle_us_p99 = status_msg_.cycle_us_max = 0.0;
  status_msg_.state.assign(kMaxStateLength, 'x');
  status_buf_ = bufferFor(status_msg_);

  status_period_us_ = std::max<std::int64_t>(1, std::llround(1e6 / cfg.channels.status_rate));
  next_status_utime_ = std::numeric_limits<std::int64_t>::min();
  cycle_us_.assign(static_cast<std::size_t>(std::max(options_.clock ? options_.cycle_capacity : 1, 1)), 0.0);
}

const char* Pipeline::state() const {
  if (counters_.accepted == 0) return "waiting";
  if (gap_since_status_) return "gap";
  return "running";
}

void Pipeline::onJointState(const void* data, int size, std::int64_t recv_utime) {
  const std::int64_t t0 = options_.clock ? options_.clock() : 0;
  ++counters_.received;
  RejectReason reason = parseJointState(data, size, spec_, &parsed_);
  bool restart = false;
  if (reason == RejectReason::kNone) reason = gate_.admit(parsed_, recv_utime, &restart);
  if (reason != RejectReason::kNone) {
    ++counters_.rejected[static_cast<std::size_t>(reason)];
    return;
  }
  ++counters_.accepted;
  authenticated_ = authenticated_ && parsed_.authenticated;
  last_utime_ = parsed_.sample.utime;
  force_restart_ = restart;
  counters_.timelines = gate_.timelines();
  counters_.source_changes = gate_.sourceChanges();
  counters_.sequence_gaps = gate_.sequenceGaps();
  early_ns_ = 0;
  process();  // publishes CONTACT_RESIDUAL and CONTACT_PINV as each is final (Early)
  if (options_.clock) {
    // The estimator's time: publishing is the sink's cost, left out.
    const double us = 1e-3 * static_cast<double>(options_.clock() - t0 - early_ns_);
    cycle_us_[static_cast<std::size_t>(cycle_next_)] = us;
    cycle_next_ = (cycle_next_ + 1) % static_cast<int>(cycle_us_.size());
    cycle_count_ = std::min(cycle_count_ + 1, static_cast<int>(cycle_us_.size()));
  }
  emit(cfg_.channels.cpf, cpf_buf_, cpf_len_);
  if (particles_len_ > 0) emit(cfg_.channels.particles, particles_buf_, particles_len_);
  // The schedule follows the sample clock; a restart (gap, new timeline or
  // source) starts it again, so that the first status after it says "gap".
  if (gap_since_status_ || last_utime_ >= next_status_utime_) {
    publishStatus(state());
    next_status_utime_ = last_utime_ + status_period_us_;
  }
}

void Pipeline::process() {
  if (force_restart_) {
    estimator_.reset();
    ++counters_.resets;
    gap_since_status_ = true;
    force_restart_ = false;
  }
  estimator_.step(parsed_.sample, out_, &early_);
  if (estimator_.restarts() != last_restarts_) {
    counters_.resets += estimator_.restarts() - last_restarts_;
    last_restarts_ = estimator_.restarts();
    gap_since_status_ = true;
  }
  encodeCpf();
  encodeParticles();
}

void Pipeline::Early::onDetection(const contact::EstimatorOutput&) {
  p_.encodeResidual();
  p_.emitEarly(p_.cfg_.channels.residual, p_.residual_buf_, p_.residual_len_);
}

void Pipeline::Early::onPinv(const contact::EstimatorOutput&) {
  p_.encodePinv();
  p_.emitEarly(p_.cfg_.channels.pinv, p_.pinv_buf_, p_.pinv_len_);
}

void Pipeline::emitEarly(const std::string& channel, const std::vector<std::uint8_t>& buf, int len) {
  if (!options_.clock) {
    emit(channel, buf, len);
    return;
  }
  const std::int64_t a = options_.clock();
  emit(channel, buf, len);
  early_ns_ += options_.clock() - a;
}

void Pipeline::encodeResidual() {
  auto& m = residual_msg_;
  m.utime = last_utime_;
  for (int i = 0; i < num_joints_; ++i) {
    m.residual[static_cast<std::size_t>(i)] = out_.residual[i];
    m.threshold[static_cast<std::size_t>(i)] = out_.threshold[i];
  }
  m.in_contact = out_.in_contact ? 1 : 0;
  m.link_index = (out_.in_contact && out_.isolated_link >= 0) ? out_.isolated_link + 1 : 0;
  residual_len_ = m.encode(residual_buf_.data(), 0, static_cast<int>(residual_buf_.size()));
}

void Pipeline::setPoint(contact_estimation::contact_point_t& pt, int link, const contact::Vec3& p_L,
                        const contact::Vec3& p_B, const contact::Vec3& f_B, double probability, double spread) {
  pt.link_index = link + 1;
  pt.link_name = cfg_.model->links[static_cast<std::size_t>(link)].link_name;
  for (int k = 0; k < 3; ++k) {
    pt.point_link[k] = p_L[k];
    pt.point_base[k] = p_B[k];
    pt.force_base[k] = f_B[k];
  }
  pt.probability = probability;
  pt.spread = spread;
}

void Pipeline::encodePinv() {
  // Pseudoinversion: one answer, or none.
  auto& p = pinv_msg_;
  p.utime = last_utime_;
  const contact::PinvResult& pr = out_.pinv;
  const bool have_pinv = out_.in_contact && pr.valid && pr.link >= 0 && pr.link < num_joints_;
  p.fit_error = out_.in_contact ? pr.fit_error : 0.0;
  p.condition_number = out_.in_contact ? pr.condition_number : 0.0;
  p.num_contacts = have_pinv ? 1 : 0;
  p.num_alternatives = 0;
  if (have_pinv) setPoint(p.contacts[0], pr.link, pr.p_L, pr.p_B, pr.f_B, 1.0, 0.0);
  pinv_len_ = p.encode(pinv_buf_.data(), 0, static_cast<int>(pinv_buf_.size()));
}

void Pipeline::encodeCpf() {
  // Particle filter: the top mode, the others as alternatives.
  auto& c = cpf_msg_;
  c.utime = last_utime_;
  c.condition_number = 0.0;
  const contact::CpfOutput& co = out_.cpf;
  int modes = (out_.in_contact && co.active) ? std::min(co.num_modes, contact::kMaxModes) : 0;
  for (int k = 0; k < modes; ++k)
    if (co.modes[k].link < 0 || co.modes[k].link >= num_joints_) modes = k;  // defensive: stop at an invalid mode
  c.num_contacts = modes > 0 ? 1 : 0;
  c.num_alternatives = modes > 1 ? modes - 1 : 0;
  c.fit_error = modes > 0 ? co.modes[0].fit_error : 0.0;
  for (int k = 0; k < modes; ++k) {
    const contact::ContactMode& m = co.modes[k];
    auto& pt = k == 0 ? c.contacts[0] : c.alternatives[static_cast<std::size_t>(k - 1)];
    setPoint(pt, m.link, m.p_L, m.p_B, m.f_B, m.probability, m.spread);
  }
  cpf_len_ = c.encode(cpf_buf_.data(), 0, static_cast<int>(cpf_buf_.size()));
}

void Pipeline::encodeParticles() {
  particles_len_ = 0;
  const contact::CpfOutput& co = out_.cpf;
  const int every = cfg_.channels.particles_decimation;
  if (!(out_.in_contact && co.active) || every <= 0) {
    particles_count_ = 0;
    return;
  }
  const bool due = particles_count_ % every == 0;
  ++particles_count_;
  if (!due) return;
  // One message holds one link's particles (in its frame): those on the
  // link of the published estimate.
  const int link = co.num_modes > 0 ? co.modes[0].link : out_.isolated_link;
  if (link < 0) return;
  const contact::ContactParticleFilter& f = estimator_.filter();
  auto& m = particles_msg_;
  const int capacity = static_cast<int>(m.weight.size());
  int k = 0;
  for (int i = 0; i < f.numParticles() && k < capacity; ++i) {
    if (f.particleLink(i) != link) continue;
    const contact::Vec3& p = f.particlePoint(i);
    auto& row = m.point_link[static_cast<std::size_t>(k)];
    row[0] = p.x();
    row[1] = p.y();
    row[2] = p.z();
    m.weight[static_cast<std::size_t>(k)] = f.particleWeight(i);
    ++k;
  }
  m.utime = last_utime_;
  m.link_index = link + 1;
  m.num_particles = k;
  particles_len_ = m.encode(particles_buf_.data(), 0, static_cast<int>(particles_buf_.size()));
}

void Pipeline::fillStatus(const char* state) {
  auto& s = status_msg_;
  s.utime = last_utime_;
  s.received = counters_.received;
  s.accepted = counters_.accepted;
  for (int i = 0; i < kNumRejectReasons; ++i) s.rejected[static_cast<std::size_t>(i)] = counters_.rejected[i];
  s.resets = counters_.resets;
  s.timelines = counters_.timelines;
  s.source_id = gate_.locked() ? gate_.sourceId() : 0;
  s.source_changes = counters_.source_changes;
  s.sequence_gaps = counters_.sequence_gaps;
  s.authenticated = (counters_.accepted > 0 && authenticated_) ? 1 : 0;
  const bool any = counters_.accepted > 0;
  s.in_contact = any && out_.in_contact ? 1 : 0;
  s.link_index = (any && out_.in_contact && out_.isolated_link >= 0) ? out_.isolated_link + 1 : 0;
  s.filter_active = any && out_.cpf.active ? 1 : 0;
  s.num_particles = s.filter_active ? estimator_.filter().numParticles() : 0;
  s.cycle_us_p50 = s.cycle_us_p99 = s.cycle_us_max = 0.0;
  if (options_.clock && cycle_count_ > 0) {
    // Nearest-rank percentiles; the buffer is discarded afterwards, so it
    // can be reordered in place.
    auto first = cycle_us_.begin();
    auto last = first + cycle_count_;
    const auto rank = [&](double p) {
      const int r = static_cast<int>(std::ceil(p * cycle_count_)) - 1;
      return std::clamp(r, 0, cycle_count_ - 1);
    };
    std::nth_element(first, first + rank(0.5), last);
    s.cycle_us_p50 = first[rank(0.5)];
    std::nth_element(first, first + rank(0.99), last);
    s.cycle_us_p99 = first[rank(0.99)];
    s.cycle_us_max = *std::max_element(first, last);
    cycle_count_ = 0;
    cycle_next_ = 0;
  }
  s.state.assign(state, std::min(std::strlen(state), kMaxStateLength));
}

void Pipeline::publishStatus(const char* state) {
  fillStatus(state);
  const int len = status_msg_.encode(status_buf_.data(), 0, static_cast<int>(status_buf_.size()));
  emit(cfg_.channels.status, status_buf_, len);
  ++statuses_;
  gap_since_status_ = false;
}

void Pipeline::emit(const std::string& channel, const std::vector<std::uint8_t>& buf, int len) {
  if (len > 0) sink_.publish(channel, buf.data(), len, last_utime_);
}

}  // namespace contactd
