#include "contactd/parameters.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>

#include <strings.h>

namespace contactd {
namespace {

/// The member `m` of a DaemonConfig, as a ParamTarget.
#define CONTACTD_FIELD(m) (+[](DaemonConfig& c) { return &c.m; })

constexpr double kNone = std::numeric_limits<double>::quiet_NaN();

Parameter number(const char* key, Field<double> f, double lo, double hi, const char* unit, const char* meaning,
                 const char* example = nullptr, const char* note = nullptr) {
  return {key, ParamKind::kNumber, f, lo, hi, unit, meaning, kNone, example, note};
}
Parameter integer(const char* key, Field<int> f, int lo, int hi, const char* unit, const char* meaning) {
  return {key, ParamKind::kInteger, f, double(lo), double(hi), unit, meaning, kNone, nullptr, nullptr};
}
Parameter flag(const char* key, Field<bool> f, const char* meaning) {
  return {key, ParamKind::kFlag, f, 0, 1, "", meaning, kNone, nullptr, nullptr};
}
Parameter perJoint(const char* key, Field<contact::VecN> f, double lo, double hi, double joint_default,
                   const char* unit, const char* meaning, const char* example = nullptr, const char* note = nullptr) {
  return {key, ParamKind::kPerJoint, f, lo, hi, unit, meaning, joint_default, example, note};
}
template <typename T>
Parameter other(const char* key, ParamKind kind, Field<T> f, const char* meaning, const char* example = nullptr,
                const char* note = nullptr) {
  return {key, kind, f, 0, 0, "", meaning, kNone, example, note};
}
Parameter channel(const char* key, Field<std::string> f, const char* meaning) {
  return other(key, ParamKind::kChannel, f, meaning);
}

using K = ParamKind;

// clang-format off
// A function-local static: usable from other translation units' static initialisers.
const std::vector<Parameter>& table() {
  static const std::vector<Parameter> k = {
  // --- robot ---
  other("robot.urdf", K::kUrdf, CONTACTD_FIELD(urdf), "the robot's URDF, relative to this file (required)",
        "lwr4plus/lwr4plus.urdf"),
  other("robot.packages", K::kPackages, CONTACTD_FIELD(packages),
        "folders of the package:// URIs in the URDF, relative to this file"),
  other("robot.geometry", K::kGeometry, CONTACTD_FIELD(geometry),
        "which URDF geometry is a link's surface: collision (visual for a link without), or visual (collision for a "
        "link without)"),
  other("robot.tip_link", K::kLinkName, CONTACTD_FIELD(tip_link),
        "last link of the estimated chain; \"\": the single leaf of the revolute chain (links off it are folded "
        "into their parent)"),
  {"robot.fixed_positions", K::kPositions, CONTACTD_FIELD(fixed_positions), -100, 100, "rad or m",
   "position of a joint off the chain (a gripper's finger), folded into its parent there; a joint not named is at 0",
   kNone, nullptr, nullptr},
  other("robot.no_surface", K::kNames, CONTACTD_FIELD(no_surface),
        "moving links that have no surface (no geometry, or ignored): never a contact candidate"),
  {"robot.gravity", K::kVector3, CONTACTD_FIELD(gravity_B), -100, 100, "m/s^2",
   "gravity in the base frame (URDF root): x, y, z; a wall or ceiling mount is a change here", kNone, nullptr, nullptr},
  {"robot.joint_sign", K::kSign, CONTACTD_FIELD(mapping.sign), -1, 1, "", "sign of the message's q, qdot and tau", 1.0,
   "[1, 1, 1, 1, 1, 1, 1]", "Message -> URDF convention per joint: q_urdf = sign * q_msg + offset (qdot and tau take the sign)."},
  perJoint("robot.joint_offset", CONTACTD_FIELD(mapping.offset), -2 * M_PI, 2 * M_PI, 0.0, "rad", "offset per joint",
           "[0, 0, 0, 0, 0, 0, 0]"),
  perJoint("robot.torque_offset", CONTACTD_FIELD(mapping.torque_offset), -100, 100, 0.0, "N m",
           "torque sensor offset per joint (URDF convention), subtracted from the measured torque (contact-identify "
           "writes it)",
           "[0, 0, 0, 0, 0, 0, 0]"),
  // --- lcm ---
  other("lcm.url", K::kLcmUrl, CONTACTD_FIELD(lcm_url), "LCM provider and address; --lcm-url overrides it",
        "\"udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304\"",
        "ttl=0 keeps what contactd sends on this host; recv_buf_size: a 4 MB socket buffer for bursts."),
  integer("lcm.queue_capacity", CONTACTD_FIELD(input.queue_capacity), 1, 1000000, "messages",
          "buffered per subscription (bursts)"),
  // --- channels ---
  channel("channels.joint_state", CONTACTD_FIELD(channels.joint_state), "in: joint_state_v2_t or joint_state_t"),
  channel("channels.residual", CONTACTD_FIELD(channels.residual), "out: residual_t"),
  channel("channels.pinv", CONTACTD_FIELD(channels.pinv), "out: contact_estimate_t, pseudoinversion"),
  channel("channels.cpf", CONTACTD_FIELD(channels.cpf), "out: contact_estimate_t, particle filter"),
  channel("channels.particles", CONTACTD_FIELD(channels.particles), "out: contact_particles_t"),
  channel("channels.status", CONTACTD_FIELD(channels.status), "out: contactd_status_v2_t"),
  integer("channels.particles_decimation", CONTACTD_FIELD(channels.particles_decimation), 0, 1000000, "samples",
          "between particle messages (0: none)"),
  number("channels.status_rate", CONTACTD_FIELD(channels.status_rate), 0.01, 1000.0, "Hz",
         "status messages per second of sample time"),
  // --- input ---
  number("input.limit_margin", CONTACTD_FIELD(input.limit_margin), 0.0, 10.0, "rad",
         "beyond the URDF joint limits before a sample is rejected"),
  number("input.max_velocity", CONTACTD_FIELD(input.max_velocity), 0.0, 1e3, "rad/s", "|qdot| above it is rejected"),
  number("input.max_torque", CONTACTD_FIELD(input.max_torque), 0.0, 1e6, "N m", "|tau| above it is rejected"),
  number("input.max_gap", CONTACTD_FIELD(estimator.max_gap), 1e-4, 10.0, "s",
         "a longer gap restarts the residual and the filter; a source silent this long may be replaced"),
  number("input.max_lead", CONTACTD_FIELD(input.max_lead), 1e-4, 10.0, "s",
         "a sample's clock may run ahead of its arrival beyond what the stream did so far"),
  integer("input.timeline_confirm", CONTACTD_FIELD(input.timeline_confirm), 1, 100000, "samples",
          "consecutive consistent samples that confirm a new timeline or source"),
  flag("input.require_source", CONTACTD_FIELD(input.require_source),
       "true: refuse joint_state_t, accept only joint_state_v2_t (source id, sequence)"),
  other("input.auth_key_file", K::kKeyFile, CONTACTD_FIELD(input.auth_key_file),
        "HMAC-SHA256 key file (owner-only, >= 16 bytes, relative to this file): every message must carry a valid "
        "MAC; empty: no authentication"),
  // --- realtime ---
  other("realtime.mode", K::kMode, CONTACTD_FIELD(realtime.mode),
        "off; try: warn and go on; enforce: refuse to start; --realtime overrides it"),
  flag("realtime.lock_memory", CONTACTD_FIELD(realtime.lock_memory), "mlockall"),
  integer("realtime.priority", CONTACTD_FIELD(realtime.priority), 0, 99, "",
          "SCHED_FIFO priority, 0 = leave the scheduler alone; --priority overrides it"),
  integer("realtime.cpu", CONTACTD_FIELD(realtime.cpu), -1, 4095, "",
          "pin the loop to this CPU, -1 = any; --cpu overrides it"),
  // --- observer ---
  perJoint("observer.gain", CONTACTD_FIELD(estimator.observer.gain), 1e-3, 1e5, 100.0, "1/s",
           "K_O, the residual's bandwidth"),
  number("observer.output_filter", CONTACTD_FIELD(estimator.observer.output_filter), 0.0, 1.0, "s",
         "low-pass on r against the velocity noise K_O M n_qdot (0: the paper's raw r)", "0.005"),
  number("observer.bias_time_constant", CONTACTD_FIELD(estimator.bias_time_constant), 0.0, 1e4, "s",
         "without contact the residual's slow mean (sensor offset, model error) is tracked and subtracted, frozen "
         "during a contact (0: off; 2.0 on a real arm)"),
  number("observer.warmup", CONTACTD_FIELD(estimator.warmup), 0.0, 60.0, "s",
         "after start or a gap: the baseline settles, no contact is declared"),
  perJoint("observer.friction.viscous", CONTACTD_FIELD(estimator.observer.friction.viscous), 0.0, 1e4, kNone,
           "N m s/rad", "viscous friction Fv (null: none)"),
  perJoint("observer.friction.coulomb", CONTACTD_FIELD(estimator.observer.friction.coulomb), 0.0, 1e4, kNone,
           "N m", "Coulomb friction Fc (null: none)"),
  number("observer.friction.smoothing_velocity", CONTACTD_FIELD(estimator.observer.friction.smoothing_velocity),
         1e-6, 10.0, "rad/s", "width of the Coulomb term's tanh"),
  // --- detector ---
  perJoint("detector.base_threshold", CONTACTD_FIELD(estimator.detector.base_threshold), 0.0, 1e4, 0.05, "N m",
           "allowance for model error (the simulated plant has none; raise it on a real arm)", nullptr,
           "Threshold per joint and sample: base_threshold + k_model * sigma_model + k_sigma * sigma,\n"
           "sigma the residual's noise predicted from the sensor noise, sigma_model the identified\n"
           "model's error as the residual sees it (detector.model_error; 0 without it).  See README."),
  other("detector.model_error", K::kModelErrorFile, CONTACTD_FIELD(model_error_file),
        "contact-identify's model_error.yaml (base-parameter covariance), relative to this file: adds k_model * "
        "sigma_model to the threshold; empty: none"),
  number("detector.k_model", CONTACTD_FIELD(estimator.detector.k_model), 0.0, 100.0, "",
         "multiple of sigma_model (the model error's std per sample) in the allowance"),
  number("detector.acceleration_filter", CONTACTD_FIELD(estimator.detector.acceleration_filter), 0.0, 1.0, "s",
         "sigma_model's acceleration: qd low-passed with this time constant (first order), then differenced "
         "(causal)"),
  number("detector.k_sigma", CONTACTD_FIELD(estimator.detector.k_sigma), 0.1, 100.0, "", "noise multiple"),
  number("detector.torque_noise", CONTACTD_FIELD(estimator.detector.torque_noise), 0.0, 100.0, "N m",
         "joint torque sensor noise (std)"),
  number("detector.velocity_noise", CONTACTD_FIELD(estimator.detector.velocity_noise), 0.0, 10.0, "rad/s",
         "velocity noise (std)"),
  number("detector.release_sigma", CONTACTD_FIELD(estimator.detector.release_sigma), 0.0, 100.0, "",
         "a joint is released when |r_j| < allowance + release_sigma * sigma (allowance = base_threshold + k_model * "
         "sigma_model; must be < k_sigma) ...",
         nullptr,
         "Release rule (changed in issue 8): a joint is released below the larger of\n"
         "allowance + release_sigma * sigma and release_ratio * threshold; the old rule was\n"
         "release_ratio * threshold alone, which latched a contact for ever when a pose-dependent\n"
         "model error stayed above half the threshold."),
  number("detector.release_ratio", CONTACTD_FIELD(estimator.detector.release_ratio), 0.0, 1.0, "",
         "... or when |r_j| < release_ratio * threshold, whichever is larger ..."),
  integer("detector.min_on_samples", CONTACTD_FIELD(estimator.detector.min_on_samples), 1, 100000, "samples",
          "... consecutive samples over threshold to start a contact"),
  integer("detector.min_off_samples", CONTACTD_FIELD(estimator.detector.min_off_samples), 1, 100000, "samples",
          "... for this many consecutive samples (every joint) to end a contact"),
  number("detector.significance", CONTACTD_FIELD(estimator.detector.significance), 0.01, 100.0, "",
         "isolation: |r_j| > significance * threshold is significant"),
  // --- pinv ---
  number("pinv.rank_tolerance", CONTACTD_FIELD(estimator.pinv.rank_tolerance), 1e-12, 1.0, "",
         "singular values < tol * sigma_max of J_i are dropped"),
  number("pinv.min_force", CONTACTD_FIELD(estimator.pinv.min_force), 0.0, 1e4, "N",
         "below it the line of action is not located"),
  number("pinv.tie_tolerance", CONTACTD_FIELD(estimator.pinv.tie_tolerance), 0.0, 1e4, "N m",
         "among candidate links whose fit is this close to the best, the surface the push meets first, "
         "then the most proximal"),
  // --- cpf ---
  flag("cpf.enabled", CONTACTD_FIELD(estimator.enable_cpf), "run the contact particle filter"),
  integer("cpf.num_particles", CONTACTD_FIELD(estimator.cpf.num_particles), 1, 100000, "", "M (eq. 8)"),
  integer("cpf.particles_per_cycle", CONTACTD_FIELD(estimator.cpf.particles_per_cycle), 1, 100000, "",
          "particles moved and weighed per sample: one iteration = num_particles / particles_per_cycle samples"),
  flag("cpf.balanced_batches", CONTACTD_FIELD(estimator.cpf.balanced_batches),
       "the same work in every sample of an iteration: the samples that resample and that end the iteration "
       "move fewer particles, the others more, and each share mixes the kinds of particles (mode, hypothesis, "
       "injected)"),
  number("cpf.init_std", CONTACTD_FIELD(estimator.cpf.init_std), 0.0, 1.0, "m",
         "initial spread around the pseudoinversion point (eq. 7)"),
  number("cpf.motion_std", CONTACTD_FIELD(estimator.cpf.motion_std), 0.0, 1.0, "m",
         "random walk per iteration (eq. 9)"),
  number("cpf.meas_scale", CONTACTD_FIELD(estimator.cpf.meas_scale), 1e-3, 1e3, "",
         "Sigma_meas = meas_scale^2 (sigma_j^2 + model_error^2) (eq. 10), sigma_j the residual's noise"),
  number("cpf.model_error", CONTACTD_FIELD(estimator.cpf.model_error), 0.0, 1e3, "N m",
         "model torque error added to the noise in quadrature"),
  number("cpf.force_prior", CONTACTD_FIELD(estimator.cpf.force_prior), 0.0, 1e6, "N",
         "std of a zero-mean prior per force component (bounds unobservable directions; 0: none)"),
  number("cpf.window", CONTACTD_FIELD(estimator.cpf.window), 0.0, 60.0, "s",
         "of residual evidence, point fixed on the link, force fixed in base (0: current sample only)"),
  integer("cpf.window_samples", CONTACTD_FIELD(estimator.cpf.window_samples), 1, 1000, "",
          "snapshots over the window (independent noise when >> 1/K_O apart)"),
  number("cpf.steady_interval", CONTACTD_FIELD(estimator.cpf.steady_interval), 0.0, 10.0, "s",
         "a snapshot is taken only while |r(t) - r(t - interval)| ..."),
  number("cpf.steady_tolerance", CONTACTD_FIELD(estimator.cpf.steady_tolerance), 0.0, 100.0, "",
         "... <= this * |r(t)| (a ramping force stays out of the window; with force_scale: on r / |r|)"),
  flag("cpf.force_scale", CONTACTD_FIELD(estimator.cpf.force_scale),
       "the window may give each snapshot its own force magnitude (a force that grows and fades), used where "
       "that explains it better, charged for the freedom; then published: the live sample's magnitude"),
  flag("cpf.force_free", CONTACTD_FIELD(estimator.cpf.force_free),
       "the window may solve the force per snapshot with the point shared (a force that turns), used where that "
       "explains it better, charged for the freedom (its particles cost O(snapshots))"),
  flag("cpf.force_drift", CONTACTD_FIELD(estimator.cpf.force_drift),
       "the window may let the force change at a constant rate with the point shared (a fingertip held by friction "
       "while the hand moves on: its push turns), used where that explains it better, charged for the freedom"),
  number("cpf.force_lead", CONTACTD_FIELD(estimator.cpf.force_lead), 0.0, 0.1, "s",
         "the published force makes up the residual's lag behind a changing force (about 1/K_O + output_filter): "
         "the live residual goes ahead by that lag along its slope over this much of the last residuals (at most "
         "128; 0: no lead, the paper); with force_scale or force_drift"),
  flag("cpf.remeasure_ruled_out", CONTACTD_FIELD(estimator.cpf.remeasure_ruled_out),
       "when the published mode leaves a link the residual has ruled out (a joint beyond it sees the force), the "
       "window's per-snapshot magnitudes, measured against that mode, are measured again against the new one; "
       "with force_scale"),
  flag("cpf.scale_challenge", CONTACTD_FIELD(estimator.cpf.scale_challenge),
       "a point drawn over the candidate links (those drift_min_joints joints see) that explains the window with one shared magnitude, "
       "within the noise and by e^5 better than the published mode with its per-snapshot magnitudes or one, takes "
       "the reference, and the magnitudes are measured again against it (a wrong first point held by the "
       "magnitudes measured against it); with force_scale"),
  flag("cpf.mixture_spread", CONTACTD_FIELD(estimator.cpf.mixture_spread),
       "a mode's spread is at least the RMS distance from its point to the contact under the mixture of the "
       "modes on its link (several modes on one link: its point is that uncertain); false: its own (its "
       "particles, its cost's curvature)"),
  other("cpf.force_frame", K::kForceFrame, CONTACTD_FIELD(estimator.cpf.force_frame),
        "frame in which the window's force is shared: base, link (a hand that follows the link), auto (the better "
        "fit at the published mode)"),
  flag("cpf.forgetting", CONTACTD_FIELD(estimator.cpf.forgetting),
       "drop the snapshots that disagree with the recent ones at the published point (a point that moved, a force "
       "that turned), with all older ones"),
  number("cpf.forget_threshold", CONTACTD_FIELD(estimator.cpf.forget_threshold), 0.5, 1000.0, "",
         "misfit per joint (chi-square / n) that marks a snapshot for forgetting"),
  number("cpf.forget_recent", CONTACTD_FIELD(estimator.cpf.forget_recent), 0.0, 10.0, "s",
         "the recent snapshots (and the live sample) the older ones must agree with ..."),
  number("cpf.forget_spread", CONTACTD_FIELD(estimator.cpf.forget_spread), 1e-4, 1.0, "m",
         "... where those alone pin the point down this well (Laplace extent; else nothing is forgotten)"),
  flag("cpf.rolling", CONTACTD_FIELD(estimator.cpf.rolling),
       "the point may roll on the link (a fingertip that keeps its orientation while the link turns under it: "
       "the contact moves by its radius times the turn), used where that explains it better, charged for the "
       "freedom"),
  flag("cpf.push_only", CONTACTD_FIELD(estimator.cpf.push_only), "the force must push into the surface"),
  number("cpf.friction_coefficient", CONTACTD_FIELD(estimator.cpf.friction_coefficient), 0.0, 10.0, "",
         "> 0: the force within this friction cone instead"),
  flag("cpf.neighbour_links", CONTACTD_FIELD(estimator.cpf.neighbour_links),
       "particles on every candidate link, not only the isolated one"),
  number("cpf.uniform_share", CONTACTD_FIELD(estimator.cpf.uniform_share), 0.0, 0.9, "",
         "share re-drawn over the candidate surfaces each iteration (uniform_share + hypothesis_share <= 0.9)"),
  flag("cpf.structure_hypotheses", CONTACTD_FIELD(estimator.cpf.structure_hypotheses),
       "seed the surface points the concurrent-axes ray meets"),
  number("cpf.hypothesis_share", CONTACTD_FIELD(estimator.cpf.hypothesis_share), 0.0, 0.5, "",
         "share of particles put on such a hypothesis"),
  flag("cpf.mode_preserving", CONTACTD_FIELD(estimator.cpf.mode_preserving),
       "resample within modes, each keeping a minimum share"),
  number("cpf.min_mode_share", CONTACTD_FIELD(estimator.cpf.min_mode_share), 0.0, 0.5, "",
         "particles kept by every mode with probability >= keep_probability"),
  number("cpf.keep_probability", CONTACTD_FIELD(estimator.cpf.keep_probability), 0.0, 0.5, "",
         "modes below this probability are let go"),
  number("cpf.cluster_radius", CONTACTD_FIELD(estimator.cpf.cluster_radius), 1e-4, 1.0, "m",
         "particles within this of a mode's seed join it"),
  number("cpf.laplace_step", CONTACTD_FIELD(estimator.cpf.laplace_step), 1e-5, 0.1, "m",
         "finite-difference step of the cost curvature behind each mode's spread"),
  number("cpf.max_spread", CONTACTD_FIELD(estimator.cpf.max_spread), 1e-3, 10.0, "m", "cap on a reported spread"),
  number("cpf.probability_smoothing", CONTACTD_FIELD(estimator.cpf.probability_smoothing), 0.0, 100.0, "s",
         "time constant of the mode probabilities"),
  number("cpf.switch_ratio", CONTACTD_FIELD(estimator.cpf.switch_ratio), 1.0, 100.0, "",
         "the published mode changes only when another is this much more probable"),
  number("cpf.settle_time", CONTACTD_FIELD(estimator.cpf.settle_time), 0.0, 100.0, "s",
         "over a contact's first settle_time the smoothing and the switch ratio grow from nothing to their values"),
  flag("cpf.paper_mode", CONTACTD_FIELD(estimator.cpf.paper_mode), "true: the paper's plain filter, for comparison"),
  other("cpf.seed", K::kSeed, CONTACTD_FIELD(estimator.cpf.seed), "random generator seed (deterministic output)"),
};
  // clang-format on
  return k;
}

struct SectionComment {
  const char* section;
  const char* comment;
};
const SectionComment kSectionComments[] = {
    {"observer.friction", "tau_fric in beta (eq. 2); the simulated plant has none"},
};

/// Shortest text that reads back as x.
std::string shortest(double x) {
  char buf[64];
  if (std::isfinite(x) && x == std::floor(x) && std::fabs(x) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", x);
    return buf;
  }
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

/// A YAML float: shortest, with a point (PyYAML reads "1e+06" as a string).
std::string yamlFloat(double x) {
  std::string s = shortest(x);
  if (s.find_first_of(".ni") != std::string::npos) return s;
  const auto e = s.find('e');
  return e == std::string::npos ? s + ".0" : s.substr(0, e) + ".0" + s.substr(e);
}

/// As in the loader's messages ("must be in [0, 10]").
std::string rangeNumber(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

std::string yamlString(const std::string& s) {
  bool plain = !s.empty();
  for (const char c : s)
    if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
          c == '/' || c == '.'))
      plain = false;
  static const char* const kReserved[] = {"y", "n", "yes", "no", "on", "off", "true", "false", "null", "~"};
  for (const char* r : kReserved)
    if (strcasecmp(s.c_str(), r) == 0) plain = false;
  if (plain) return s;
  std::string q = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

std::string vectorText(const contact::VecN& v) {
  if (v.size() == 0) return "null";
  std::string s = "[";
  for (int i = 0; i < v.size(); ++i) s += (i ? ", " : "") + yamlFloat(v[i]);
  return s + "]";
}

std::string escapeCell(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

const DaemonConfig& defaults() {
  static const DaemonConfig cfg;
  return cfg;
}

bool perJointKind(ParamKind k) { return k == ParamKind::kPerJoint || k == ParamKind::kSign; }

}  // namespace

std::string Parameter::section() const {
  const std::string k = key;
  return k.substr(0, k.rfind('.'));
}

std::string Parameter::leaf() const {
  const std::string k = key;
  return k.substr(k.rfind('.') + 1);
}

const std::vector<Parameter>& parameters() { return table(); }

const Parameter* findParameter(const std::string& key) {
  for (const Parameter& p : table())
    if (key == p.key) return &p;
  return nullptr;
}

const char* sectionComment(const std::string& section) {
  for (const SectionComment& s : kSectionComments)
    if (section == s.section) return s.comment;
  return "";
}

std::string valueText(const Parameter& p, const DaemonConfig& cfg) {
  // The fields are read, never written, here.
  DaemonConfig& c = const_cast<DaemonConfig&>(cfg);
  switch (p.kind) {
    case ParamKind::kNumber:
      return yamlFloat(*p.field<double>(c));
    case ParamKind::kInteger:
      return std::to_string(*p.field<int>(c));
    case ParamKind::kSeed:
      return std::to_string(*p.field<std::uint64_t>(c));
    case ParamKind::kFlag:
      return *p.field<bool>(c) ? "true" : "false";
    case ParamKind::kMode:
      return yamlString(realtimeModeName(*p.field<RealtimeMode>(c)));
    case ParamKind::kPerJoint:
    case ParamKind::kSign:
      return vectorText(*p.field<contact::VecN>(c));
    case ParamKind::kVector3:
      return vectorText(*p.field<contact::Vec3>(c));
    case ParamKind::kUrdf:
    case ParamKind::kLcmUrl:
    case ParamKind::kChannel:
    case ParamKind::kKeyFile:
    case ParamKind::kModelErrorFile:
      return yamlString(*p.field<std::string>(c));
    case ParamKind::kPackages: {
      std::string s;
      for (const auto& [name, folder] : *p.field<contact::PackageMap>(c))
        s += (s.empty() ? "" : ", ") + yamlString(name) + ": " + yamlString(folder);
      return "{" + s + "}";
    }
    case ParamKind::kGeometry:
    case ParamKind::kForceFrame:
    case ParamKind::kLinkName:
      return yamlString(*p.field<std::string>(c));
    case ParamKind::kNames: {
      std::string s;
      for (const std::string& name : *p.field<std::vector<std::string>>(c))
        s += (s.empty() ? "" : ", ") + yamlString(name);
      return "[" + s + "]";
    }
    case ParamKind::kPositions: {
      std::string s;
      for (const auto& [name, q] : *p.field<std::map<std::string, double>>(c))
        s += (s.empty() ? "" : ", ") + yamlString(name) + ": " + yamlFloat(q);
      return "{" + s + "}";
    }
  }
  return "";
}

std::string defaultText(const Parameter& p) {
  if (perJointKind(p.kind)) return std::isnan(p.joint_default) ? "null" : yamlFloat(p.joint_default);
  if (p.kind == ParamKind::kUrdf) return "(required)";
  return valueText(p, defaults());
}

std::string rangeText(const Parameter& p) {
  switch (p.kind) {
    case ParamKind::kInteger:
      return "[" + std::to_string(static_cast<long long>(p.lo)) + ", " + std::to_string(static_cast<long long>(p.hi)) +
             "]";
    case ParamKind::kNumber:
    case ParamKind::kVector3:
      return "[" + rangeNumber(p.lo) + ", " + rangeNumber(p.hi) + "]";
    case ParamKind::kPerJoint:
      return "[" + rangeNumber(p.lo) + ", " + rangeNumber(p.hi) + "] per joint";
    case ParamKind::kSign:
      return "1 | -1 per joint";
    case ParamKind::kSeed:
      return "[0, 2^64 - 1]";
    case ParamKind::kFlag:
      return "true | false";
    case ParamKind::kMode: {
      std::string s;
      for (const RealtimeMode m : kRealtimeModes) s += (s.empty() ? "" : " | ") + std::string(realtimeModeName(m));
      return s;
    }
    case ParamKind::kUrdf:
      return "path";
    case ParamKind::kPackages:
      return "{name: folder}";
    case ParamKind::kGeometry:
      return "collision | visual";
    case ParamKind::kForceFrame:
      return "base | link | auto";
    case ParamKind::kLinkName:
      return "link name or \"\"";
    case ParamKind::kNames:
      return "[link names]";
    case ParamKind::kPositions:
      return "{joint: [" + rangeNumber(p.lo) + ", " + rangeNumber(p.hi) + "]}";
    case ParamKind::kLcmUrl:
      return "udpm | memq | file | tcpq://...";
    case ParamKind::kChannel:
      return "letters, digits, _ - / . (<= 63)";
    case ParamKind::kKeyFile:
    case ParamKind::kModelErrorFile:
      return "path or \"\"";
  }
  return "";
}

std::string parametersYaml() {
  std::string out =
      "# contactd configuration for the KUKA LWR4+ reference model.\n"
      "# Written by `contactd --print-parameters --format yaml` from the parameter table\n"
      "# (daemon/src/parameters.cpp); tests/daemon/test_parameters.sh checks that it is.\n"
      "# Paths are relative to this file.  Unknown keys and out-of-range values are\n"
      "# errors that name the key.  Beside every value: unit, range, meaning.\n"
      "# Per-joint values: one number for every joint, or a list of one per joint.\n";
  std::vector<std::string> open;  // the sections written so far, outermost first
  for (const Parameter& p : table()) {
    // Open the sections of p's key path that differ from the previous one's.
    std::vector<std::string> path;
    const std::string key = p.key;
    for (std::size_t pos = key.find('.'); pos != std::string::npos; pos = key.find('.', pos + 1))
      path.push_back(key.substr(0, pos));
    std::size_t same = 0;
    while (same < open.size() && same < path.size() && open[same] == path[same]) ++same;
    for (std::size_t d = same; d < path.size(); ++d) {
      if (d == 0) out += "\n";
      const std::string& s = path[d];
      std::string line = std::string(2 * d, ' ') + s.substr(s.rfind('.') + 1) + ":";
      const std::string comment = sectionComment(s);
      if (!comment.empty()) line += std::string(line.size() < 30 ? 30 - line.size() : 1, ' ') + "# " + comment;
      out += line + "\n";
    }
    open = path;
    const std::string indent(2 * path.size(), ' ');
    if (p.note) {
      std::istringstream lines(p.note);
      for (std::string l; std::getline(lines, l);) out += indent + "# " + l + "\n";
    }
    std::string line = indent + p.leaf() + ": " + (p.example ? p.example : defaultText(p));
    std::string comment = *p.unit ? std::string(p.unit) + ", " : "";
    comment += rangeText(p);
    if (p.example && p.kind != ParamKind::kUrdf) comment += ", default " + defaultText(p);
    comment += ": " + std::string(p.meaning);
    line += std::string(line.size() < 30 ? 30 - line.size() : 1, ' ') + "# " + comment;
    out += line + "\n";
  }
  return out;
}

std::string parametersMarkdown() {
  std::string out =
      "| Key | Default | Range | Unit | Meaning |\n"
      "|---|---|---|---|---|\n";
  for (const Parameter& p : table()) {
    std::string meaning = p.meaning;
    if (p.example && p.kind != ParamKind::kUrdf)
      meaning += " (`config/lwr4plus.yaml`: `" + std::string(p.example) + "`)";
    out += "| `" + std::string(p.key) + "` | `" + escapeCell(defaultText(p)) + "` | " + escapeCell(rangeText(p)) +
           " | " + p.unit + " | " + escapeCell(meaning) + " |\n";
  }
  return out;
}

std::string parameterValues(const DaemonConfig& cfg) {
  std::string out;
  for (const Parameter& p : table()) {
    out += std::string(p.key) + " = " + valueText(p, cfg);
    if (*p.unit) out += std::string(" ") + p.unit;
    out += "\n";
  }
  return out;
}

}  // namespace contactd
