#pragma once
/// \file pipeline.hpp
/// contactd's per-sample path, without any transport: raw joint_state_t
/// bytes in, encoded output messages out to a Sink.  The live daemon feeds it
/// from an LCM subscription, replay from a log file, tests and the fuzzer
/// directly.  After construction onJointState() allocates nothing and makes
/// no system call of its own (the Sink decides what publishing costs).

#include <array>
#include <climits>
#include <cstdint>
#include <string>
#include <vector>

#include "contact/contact_estimator.hpp"
#include "contact_estimation/contact_estimate_t.hpp"
#include "contact_estimation/contact_particles_t.hpp"
#include "contact_estimation/contactd_status_v2_t.hpp"
#include "contact_estimation/residual_t.hpp"
#include "contactd/config.hpp"
#include "contactd/input.hpp"

namespace contactd {

/// Where the pipeline's encoded messages go.
class Sink {
 public:
  virtual ~Sink() = default;
  /// One encoded message on `channel`; `data` is valid during the call only.
  /// utime: the sample time it answers (the last accepted sample's for a
  /// status), us.
  virtual void publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t utime) = 0;
};

/// The input checks' spec from a configuration (model limits, mapping,
/// input.* keys, the authentication key bound to the joint-state channel).
InputSpec makeInputSpec(const DaemonConfig& cfg);

/// Totals since start.  received == accepted + sum(rejected) always holds.
struct PipelineCounters {
  std::int64_t received = 0;
  std::int64_t accepted = 0;
  std::array<std::int64_t, kNumRejectReasons> rejected{};
  std::int64_t resets = 0;          ///< residual/filter restarts after a gap or a timeline change
  std::int64_t timelines = 0;       ///< new timelines taken after confirmation
  std::int64_t source_changes = 0;  ///< re-locks onto another source
  std::int64_t sequence_gaps = 0;   ///< messages missing from the locked source's sequence
  std::int64_t rejectedTotal() const {
    std::int64_t s = 0;
    for (auto r : rejected) s += r;
    return s;
  }
};

/// Monotonic clock in nanoseconds, for the cycle-time statistics.
using ClockFn = std::int64_t (*)();

/// Options that do not come from the configuration file.
struct PipelineOptions {
  /// Time the estimation step with this clock (live); nullptr: no timing,
  /// the status carries cycle_us_* = 0 (replay: deterministic output).
  ClockFn clock = nullptr;
  /// Cycle times kept between two status messages for the percentiles (the
  /// most recent ones if more arrive).
  int cycle_capacity = 1 << 16;
};

/// Decode, validate, map, estimate, encode: one call per JOINT_STATE message.
class Pipeline {
 public:
  /// Sizes every buffer and message from the config (model, particles).  The
  /// config's model and surfaces must outlive the pipeline.
  Pipeline(const DaemonConfig& cfg, Sink& sink, const PipelineOptions& options = PipelineOptions());

  /// Handle one raw JOINT_STATE message.  Never throws; a rejected message is
  /// counted by reason.  An accepted one produces CONTACT_RESIDUAL,
  /// CONTACT_PINV and CONTACT_CPF, CONTACT_PARTICLES every
  /// channels.particles_decimation samples while the filter is active, and
  /// CONTACT_STATUS at channels.status_rate Hz of sample time, in that
  /// order.  CONTACT_RESIDUAL (the detection) goes out as soon as the
  /// detector has decided, before pseudoinversion, and CONTACT_PINV before
  /// the particle filter runs (contact::StepListener): a detection waits
  /// neither for the estimates nor for the filter's start (0.4 ms here).
  /// Without a receive time (tests, fuzzing): every jump of the sample
  /// clock then waits for confirmation (see InputGate).
  void onJointState(const void* data, int size) { onJointState(data, size, InputGate::kUnknownReceiveTime); }
  /// The same with the time the message was received (live: the monotonic
  /// clock; replay: the log event's timestamp), us: it tells a silent source
  /// from a sample stamped in the future.
  void onJointState(const void* data, int size, std::int64_t recv_utime);

  /// Publish a status now with the given state ("waiting", "running",
  /// "gap", "stopping"), e.g. the last one on shutdown or while no samples arrive.
  void publishStatus(const char* state);

  const PipelineCounters& counters() const { return counters_; }
  /// The estimator's output for the last accepted sample.
  const contact::EstimatorOutput& lastOutput() const { return out_; }
  const contact::ContactEstimator& estimator() const { return estimator_; }
  /// utime of the last accepted sample (meaningful once accepted > 0), us.
  std::int64_t lastUtime() const { return last_utime_; }
  /// The state the next periodic status reports.
  const char* state() const;
  /// Status messages published so far.
  std::int64_t statuses() const { return statuses_; }

 private:
  /// The estimator's early parts, published as each is final.
  class Early : public contact::StepListener {
   public:
    explicit Early(Pipeline& p) : p_(p) {}
    void onDetection(const contact::EstimatorOutput&) override;
    void onPinv(const contact::EstimatorOutput&) override;

   private:
    Pipeline& p_;
  };

  void process();
  void encodeResidual();
  void encodePinv();
  void encodeCpf();
  void encodeParticles();
  /// emit() inside the timed step: its time is the sink's, kept out of the cycle time.
  void emitEarly(const std::string& channel, const std::vector<std::uint8_t>& buf, int len);
  void fillStatus(const char* state);
  void emit(const std::string& channel, const std::vector<std::uint8_t>& buf, int len);
  void setPoint(contact_estimation::contact_point_t& pt, int link, const contact::Vec3& p_L, const contact::Vec3& p_B,
                const contact::Vec3& f_B, double probability, double spread);

  const DaemonConfig& cfg_;
  Sink& sink_;
  PipelineOptions options_;
  int num_joints_ = 0;
  contact::ContactEstimator estimator_;
  Early early_{*this};
  std::int64_t early_ns_ = 0;  ///< time spent publishing inside this cycle's step (with a clock)
  InputSpec spec_;
  InputGate gate_;
  ParsedSample parsed_;
  bool authenticated_ = false;  ///< every accepted sample so far carried a valid MAC
  contact::EstimatorOutput out_;
  PipelineCounters counters_;

  std::int64_t last_utime_ = 0;
  bool force_restart_ = false;

  // Output cadence.
  std::int64_t next_status_utime_ = 0;
  std::int64_t status_period_us_ = 0;
  bool gap_since_status_ = false;
  std::int64_t last_restarts_ = 0;
  std::int64_t particles_count_ = 0;
  std::int64_t statuses_ = 0;

  // Cycle times (us) since the last status.
  std::vector<double> cycle_us_;
  int cycle_count_ = 0;
  int cycle_next_ = 0;

  // Long-lived messages, sized once; only their count fields change.
  contact_estimation::residual_t residual_msg_;
  contact_estimation::contact_estimate_t pinv_msg_;
  contact_estimation::contact_estimate_t cpf_msg_;
  contact_estimation::contact_particles_t particles_msg_;
  contact_estimation::contactd_status_v2_t status_msg_;
  std::vector<std::uint8_t> residual_buf_;
  std::vector<std::uint8_t> pinv_buf_;
  std::vector<std::uint8_t> cpf_buf_;
  std::vector<std::uint8_t> particles_buf_;
  std::vector<std::uint8_t> status_buf_;
  int residual_len_ = 0;
  int pinv_len_ = 0;
  int cpf_len_ = 0;
  int particles_len_ = 0;
};

}  // namespace contactd
