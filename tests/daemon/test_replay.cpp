// Replay: event order and timestamps, the input copy, determinism.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include "contactd/replay.hpp"
#include "daemon_test_support.hpp"

namespace {

using contactd_test::defaultConfig;
using contactd_test::sourcePath;
namespace fs = std::filesystem;

struct Ev {
  std::int64_t timestamp;
  std::string channel;
  std::string data;
};

std::vector<Ev> readAll(const std::string& path) {
  std::vector<Ev> v;
  lcm::LogFile log(path, "r");
  EXPECT_TRUE(log.good()) << path;
  while (const lcm::LogEvent* e = log.readNextEvent())
    v.push_back({e->timestamp, e->channel, std::string(static_cast<const char*>(e->data), e->datalen)});
  return v;
}

std::string bytesOf(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

std::string tempPath(const std::string& name) {
  return (fs::temp_directory_path() / ("contactd_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

const std::string kGoldenIn = sourcePath("tests/data/golden_in.lcmlog");

TEST(Replay, CopiesEachInputEventThenItsOutputsWithTheInputTimestamps) {
  const auto& cfg = defaultConfig();
  const std::string out = tempPath("copy.lcmlog");
  const contactd::ReplayResult r = contactd::runReplay(cfg, kGoldenIn, out);
  const auto in = readAll(kGoldenIn);
  const auto got = readAll(out);
  ASSERT_GT(in.size(), 1000u);
  EXPECT_EQ(r.events, static_cast<std::int64_t>(in.size()));
  EXPECT_EQ(r.written, static_cast<std::int64_t>(got.size()));
  EXPECT_EQ(r.counters.accepted, r.joint_states);
  std::size_t j = 0;
  std::int64_t joint_states = 0;
  for (const auto& e : in) {
    ASSERT_LT(j, got.size());
    EXPECT_EQ(got[j].channel, e.channel);
    EXPECT_EQ(got[j].timestamp, e.timestamp);
    EXPECT_EQ(got[j].data, e.data);
    ++j;
    if (e.channel != cfg.channels.joint_state) continue;
    ++joint_states;
    // Its outputs follow it, stamped with its timestamp.
    ASSERT_LT(j + 2, got.size());
    EXPECT_EQ(got[j].channel, cfg.channels.residual);
    EXPECT_EQ(got[j + 1].channel, cfg.channels.pinv);
    EXPECT_EQ(got[j + 2].channel, cfg.channels.cpf);
    while (j < got.size() && got[j].channel != cfg.channels.joint_state &&
           got[j].channel != contactd::contract::kTruthChannel) {
      EXPECT_EQ(got[j].timestamp, e.timestamp);
      ++j;
    }
  }
  // Then the last status.
  ASSERT_EQ(j + 1, got.size());
  EXPECT_EQ(got[j].channel, cfg.channels.status);
  contact_estimation::contactd_status_v2_t st;
  ASSERT_GT(st.decode(got[j].data.data(), 0, static_cast<int>(got[j].data.size())), 0);
  EXPECT_EQ(st.state, "stopping");
  EXPECT_EQ(st.accepted, joint_states);
  EXPECT_EQ(st.cycle_us_max, 0.0);
  fs::remove(out);
}

TEST(Replay, TwoRunsGiveTheSameBytes) {
  const auto& cfg = defaultConfig();
  const std::string a = tempPath("a.lcmlog"), b = tempPath("b.lcmlog");
  contactd::runReplay(cfg, kGoldenIn, a);
  contactd::runReplay(cfg, kGoldenIn, b);
  const std::string ba = bytesOf(a), bb = bytesOf(b);
  EXPECT_GT(ba.size(), 100000u);
  EXPECT_TRUE(ba == bb) << "replay is not deterministic";
  fs::remove(a);
  fs::remove(b);
}

TEST(Replay, NoCopyInputWritesOnlyTheOutputs) {
  const auto& cfg = defaultConfig();
  const std::string out = tempPath("nocopy.lcmlog");
  contactd::ReplayOptions opt;
  opt.copy_input = false;
  const auto r = contactd::runReplay(cfg, kGoldenIn, out, opt);
  const auto got = readAll(out);
  for (const auto& e : got) {
    EXPECT_NE(e.channel, cfg.channels.joint_state);
    EXPECT_NE(e.channel, contactd::contract::kTruthChannel);
  }
  EXPECT_EQ(static_cast<std::int64_t>(got.size()), r.written);
  fs::remove(out);
}

TEST(Replay, AReplayOfAReplayDoesNotDuplicateTheEstimates) {
  const auto& cfg = defaultConfig();
  const std::string first = tempPath("first.lcmlog"), second = tempPath("second.lcmlog");
  const auto r1 = contactd::runReplay(cfg, kGoldenIn, first);
  const auto r2 = contactd::runReplay(cfg, first, second);
  EXPECT_EQ(r2.skipped, r1.written - r1.events);
  EXPECT_TRUE(bytesOf(first) == bytesOf(second));
  fs::remove(first);
  fs::remove(second);
}

TEST(Replay, MissingInputOrUnwritableOutputThrows) {
  const auto& cfg = defaultConfig();
  EXPECT_THROW(contactd::runReplay(cfg, "/nonexistent/in.lcmlog", tempPath("x.lcmlog")), contactd::ReplayError);
  EXPECT_THROW(contactd::runReplay(cfg, kGoldenIn, "/nonexistent/dir/out.lcmlog"), contactd::ReplayError);
}

}  // namespace
