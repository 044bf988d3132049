// Replays every file of a fuzz corpus directory through the fuzz target (a
// normal executable, no libFuzzer needed): a crash or a failed check aborts.
//   fuzz_corpus_replay DIR            replay, require at least 20 inputs
//   fuzz_corpus_replay --seeds DIR    write the hand-made seed inputs to DIR

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "corpus_replay.hpp"

#include "contactd/config.hpp"
#include "contactd_testing/synthetic_scenario.hpp"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

void put64(Bytes& b, std::size_t at, std::uint64_t v) {
  for (int i = 7; i >= 0; --i, v >>= 8) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v);
}
void put32(Bytes& b, std::size_t at, std::uint32_t v) {
  for (int i = 3; i >= 0; --i, v >>= 8) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v);
}
void putDouble(Bytes& b, std::size_t at, double d) {
  std::uint64_t v;
  std::memcpy(&v, &d, 8);
  put64(b, at, v);
}

int writeSeeds(const std::string& dir) {
  const auto cfg = contactd::loadConfig(CONTACT_SOURCE_DIR "/config/lwr4plus.yaml");
  contactd_testing::SyntheticConfig sc;
  sc.duration = 1.5;
  sc.onset = 0.5;
  const contactd_testing::SyntheticScenario s(*cfg.model, *cfg.surfaces, sc);
  fs::create_directories(dir);
  const auto write = [&](const std::string& name, const Bytes& b) {
    std::ofstream f(fs::path(dir) / ("seed_" + name), std::ios::binary);
    f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  };
  const int n = cfg.model->n();
  const auto at = [&](int array, int joint) { return static_cast<std::size_t>(20 + 8 * (array * n + joint)); };
  const Bytes good = s.encoded(2);
  write("valid_free", good);
  write("valid_contact", s.encoded(1400));
  write("valid_later", s.encoded(700));
  Bytes b = good;
  put64(b, 8, 0);
  write("utime_zero", b);
  b = good, put64(b, 8, static_cast<std::uint64_t>(-1000));
  write("utime_negative", b);
  b = good, put64(b, 8, static_cast<std::uint64_t>(INT64_MAX));
  write("utime_max", b);
  b = good, put64(b, 8, (std::uint64_t{1} << 62) - 1);
  write("utime_largest_valid", b);
  write("empty", Bytes());
  write("one_byte", Bytes{0x40});
  write("fingerprint_only", Bytes(good.begin(), good.begin() + 8));
  write("truncated_header", Bytes(good.begin(), good.begin() + 19));
  write("truncated_positions", Bytes(good.begin(), good.begin() + 60));
  write("truncated_last_byte", Bytes(good.begin(), good.end() - 1));
  b = good, b.push_back(0);
  write("trailing_byte", b);
  b = good, b[0] ^= 0x01;
  write("wrong_fingerprint", b);
  b = good, put64(b, 0, 0);
  write("zero_fingerprint", b);
  b = good, put32(b, 16, 0xffffffffu);
  write("num_joints_minus_one", b);
  b = good, put32(b, 16, 0x80000000u);
  write("num_joints_most_negative", b);
  b = good, put32(b, 16, 0x7fffffffu);
  write("num_joints_huge", b);
  b = good, put32(b, 16, 0);
  write("num_joints_zero", b);
  {
    contact::VecN q = contact::VecN::Zero(6);
    write("six_joints", contactd_testing::encodeJointState(2000000, q, q, q));
    contact::VecN q8 = contact::VecN::Zero(8);
    write("eight_joints", contactd_testing::encodeJointState(2000000, q8, q8, q8));
  }
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  b = good, putDouble(b, at(0, 0), nan);
  write("nan_position", b);
  b = good, putDouble(b, at(1, 3), nan);
  write("nan_velocity", b);
  b = good, putDouble(b, at(2, 6), -inf);
  write("inf_torque", b);
  b = good, putDouble(b, at(0, 1), 2.5);
  write("beyond_limit", b);
  b = good, putDouble(b, at(0, 1), 2.28);
  write("within_margin", b);
  b = good, putDouble(b, at(1, 5), 11.0);
  write("velocity_too_high", b);
  b = good, putDouble(b, at(2, 2), -1001.0);
  write("torque_too_high", b);
  b = good, putDouble(b, at(2, 2), 999.0);
  write("torque_large_valid", b);
  b = good, putDouble(b, at(0, 4), 1e-310);
  write("subnormal_position", b);
  std::printf("seeds written to %s\n", dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--seeds") return writeSeeds(argv[2]);
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_corpus_replay DIR | --seeds DIR\n");
    return 2;
  }
  return contact_fuzz::replayCorpus(argv[1], 20, "fuzz_corpus_replay", "no crash, counters add up");
}
