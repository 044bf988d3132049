#pragma once
// Helpers shared by the daemon's gtests: the default config, a sink that
// decodes and keeps everything, and joint_state_t byte surgery.

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "contactd/config.hpp"
#include "contactd/pipeline.hpp"

namespace contactd_test {

inline std::string sourcePath(const std::string& rel) { return std::string(CONTACT_SOURCE_DIR) + "/" + rel; }

/// The default configuration, loaded once.
inline const contactd::DaemonConfig& defaultConfig() {
  static const contactd::DaemonConfig cfg = contactd::loadConfig(sourcePath("config/lwr4plus.yaml"));
  return cfg;
}

/// Keeps every message, decoded, per channel.
class RecordingSink : public contactd::Sink {
 public:
  explicit RecordingSink(const contactd::Channels& ch) : ch_(ch) {}
  void publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t utime) override {
    order.push_back(channel);
    utimes.push_back(utime);
    if (channel == ch_.residual)
      decodeInto(residual, data, size);
    else if (channel == ch_.pinv)
      decodeInto(pinv, data, size);
    else if (channel == ch_.cpf)
      decodeInto(cpf, data, size);
    else if (channel == ch_.particles)
      decodeInto(particles, data, size);
    else if (channel == ch_.status)
      decodeInto(status, data, size);
    else
      ++unknown;
  }
  void clear() {
    order.clear();
    utimes.clear();
    residual.clear();
    pinv.clear();
    cpf.clear();
    particles.clear();
    status.clear();
  }
  std::vector<std::string> order;
  std::vector<std::int64_t> utimes;
  std::vector<contact_estimation::residual_t> residual;
  std::vector<contact_estimation::contact_estimate_t> pinv;
  std::vector<contact_estimation::contact_estimate_t> cpf;
  std::vector<contact_estimation::contact_particles_t> particles;
  std::vector<contact_estimation::contactd_status_v2_t> status;
  int unknown = 0;
  int undecodable = 0;

 private:
  template <typename T>
  void decodeInto(std::vector<T>& v, const std::uint8_t* data, int size) {
    T m;
    if (m.decode(data, 0, size) != size) {
      ++undecodable;
      return;
    }
    v.push_back(m);
  }
  const contactd::Channels& ch_;
};

// joint_state_t layout: fingerprint 0..7, utime 8..15, num_joints 16..19,
// position 20.., velocity 20+8n.., torque 20+16n...
inline void putBigEndian64(std::vector<std::uint8_t>& b, std::size_t at, std::uint64_t v) {
  for (int i = 7; i >= 0; --i, v >>= 8) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v & 0xff);
}
inline void putBigEndian32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 3; i >= 0; --i, v >>= 8) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v & 0xff);
}
inline void putDouble(std::vector<std::uint8_t>& b, std::size_t at, double d) {
  std::uint64_t v;
  std::memcpy(&v, &d, 8);
  putBigEndian64(b, at, v);
}
inline void putUtime(std::vector<std::uint8_t>& b, std::int64_t utime) {
  putBigEndian64(b, 8, static_cast<std::uint64_t>(utime));
}
/// Offset of array a (0 position, 1 velocity, 2 torque), joint j.
inline std::size_t valueOffset(int n, int a, int j) { return static_cast<std::size_t>(20 + 8 * (a * n + j)); }

inline std::int64_t rejected(const contactd::Pipeline& p, contactd::RejectReason r) {
  return p.counters().rejected[static_cast<std::size_t>(r)];
}

}  // namespace contactd_test
