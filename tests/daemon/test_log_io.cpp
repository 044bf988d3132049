// contactd::LogReader and LogWriter: round trip, the bytes LCM writes, each
// kind of damage with its offset and size, the 2^31-1 header that crashes
// LCM 1.3.1's reader, the size limit, resynchronisation, write failures.
// And runReplay on top of them: damage counted, unusable files refused,
// a stop request ends on a last status.

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "contactd/log_io.hpp"
#include "contactd/replay.hpp"
#include "daemon_test_support.hpp"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;
using contactd::LogDamage;
using contactd::LogEvent;
using contactd::LogReader;
using contactd::LogReaderOptions;
using contactd::LogWriter;

std::string tempPath(const std::string& name) {
  return (fs::temp_directory_path() / ("contactd_logio_" + std::to_string(::getpid()) + "_" + name)).string();
}

void put(Bytes& b, std::uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

Bytes event(std::int64_t num, std::int64_t ts, const std::string& channel, const Bytes& data, std::int64_t chlen = -1,
            std::int64_t datalen = -1, std::uint32_t sync = contactd::kLogSync) {
  Bytes b;
  put(b, sync, 4);
  put(b, static_cast<std::uint64_t>(num), 8);
  put(b, static_cast<std::uint64_t>(ts), 8);
  put(b, static_cast<std::uint64_t>(chlen < 0 ? static_cast<std::int64_t>(channel.size()) : chlen), 4);
  put(b, static_cast<std::uint64_t>(datalen < 0 ? static_cast<std::int64_t>(data.size()) : datalen), 4);
  b.insert(b.end(), channel.begin(), channel.end());
  b.insert(b.end(), data.begin(), data.end());
  return b;
}

Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes b;
  for (const auto& p : parts) b.insert(b.end(), p.begin(), p.end());
  return b;
}

struct Read {
  std::vector<std::int64_t> offsets, timestamps, eventnums;
  std::vector<std::string> channels;
  std::vector<Bytes> data;
  std::vector<LogDamage> damages;
};

Read readMemory(const Bytes& b, const LogReaderOptions& opt = LogReaderOptions()) {
  LogReader r(b.data(), b.size(), "mem", opt);
  Read out;
  LogEvent ev;
  while (r.next(&ev)) {
    out.offsets.push_back(ev.offset);
    out.timestamps.push_back(ev.timestamp);
    out.eventnums.push_back(ev.eventnum);
    out.channels.emplace_back(ev.channel);
    out.data.emplace_back(ev.data, ev.data + ev.datalen);
  }
  out.damages = r.damages();
  return out;
}

Bytes fileBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void writeFile(const std::string& path, const Bytes& b) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

const Bytes kData(40, 0x5a);
const Bytes e0 = event(0, 1000, "JOINT_STATE", kData);
const Bytes e1 = event(1, 2000, "CONTACT_TRUTH", Bytes(12, 1));
const Bytes e2 = event(2, 3000, "JOINT_STATE", kData);

TEST(LogIo, WriterAndReaderRoundTripAndWriteWhatLcmWrites) {
  const std::string ours = tempPath("ours.lcmlog"), theirs = tempPath("lcm.lcmlog");
  {
    LogWriter w(ours);
    w.write(1000, "JOINT_STATE", kData.data(), static_cast<std::int64_t>(kData.size()));
    w.write(2000, "CONTACT_TRUTH", Bytes(12, 1).data(), 12);
    w.write(3000, "JOINT_STATE", kData.data(), static_cast<std::int64_t>(kData.size()));
    w.write(4000, "EMPTY", nullptr, 0);
    EXPECT_EQ(w.events(), 4);
    EXPECT_EQ(w.offset(), static_cast<std::int64_t>(e0.size() + e1.size() + e2.size() + 28 + 5));
    w.close();
  }
  {
    lcm::LogFile l(theirs, "w");
    const auto put_ev = [&](std::int64_t ts, const std::string& ch, const Bytes& d) {
      lcm::LogEvent ev;
      ev.eventnum = 0;
      ev.timestamp = ts;
      ev.channel = ch;
      ev.datalen = static_cast<std::int32_t>(d.size());
      ev.data = const_cast<std::uint8_t*>(d.data());
      ASSERT_EQ(l.writeEvent(&ev), 0);
    };
    put_ev(1000, "JOINT_STATE", kData);
    put_ev(2000, "CONTACT_TRUTH", Bytes(12, 1));
    put_ev(3000, "JOINT_STATE", kData);
    put_ev(4000, "EMPTY", Bytes());
  }
  const Bytes b = fileBytes(ours);
  EXPECT_TRUE(b == fileBytes(theirs)) << "LogWriter's bytes differ from lcm::LogFile's (event numbers from 0)";
  const Read r = readMemory(b);
  ASSERT_EQ(r.channels.size(), 4u);
  EXPECT_TRUE(r.damages.empty());
  EXPECT_EQ(r.eventnums, (std::vector<std::int64_t>{0, 1, 2, 3}));
  EXPECT_EQ(r.timestamps, (std::vector<std::int64_t>{1000, 2000, 3000, 4000}));
  EXPECT_EQ(r.channels[1], "CONTACT_TRUTH");
  EXPECT_EQ(r.data[0], kData);
  EXPECT_TRUE(r.data[3].empty());
  // The same through a FILE* with a tiny buffer.
  std::FILE* f = std::fopen(ours.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  LogReaderOptions opt;
  opt.initial_buffer = 8;
  LogReader fr(f, ours, opt);
  LogEvent ev;
  int n = 0;
  while (fr.next(&ev)) EXPECT_EQ(ev.offset, r.offsets[static_cast<std::size_t>(n++)]);
  EXPECT_EQ(n, 4);
  EXPECT_TRUE(fr.damages().empty());
  std::fclose(f);
  fs::remove(ours);
  fs::remove(theirs);
}

TEST(LogIo, TheHeaderThatCrashesLcm131IsDamageNotAnAllocation) {
  // 139 bytes: a header saying 2^31-1 data bytes, an 11-byte channel, 100 bytes.
  const Bytes b = event(0, 0, "JOINT_STATE", Bytes(100, 0), -1, 0x7fffffff);
  ASSERT_EQ(b.size(), 139u);
  const Read r = readMemory(b);
  EXPECT_TRUE(r.channels.empty());
  ASSERT_EQ(r.damages.size(), 1u);
  EXPECT_EQ(r.damages[0].offset, 0);
  EXPECT_EQ(r.damages[0].skipped, 139);
  EXPECT_EQ(r.damages[0].sync_words, 1);
  EXPECT_NE(r.damages[0].what.find("bad data length 2147483647"), std::string::npos) << r.damages[0].what;
  // Also from a file, where the limit is the bytes left as well.
  const std::string path = tempPath("huge.lcmlog");
  writeFile(path, b);
  std::FILE* f = std::fopen(path.c_str(), "rb");
  LogReader fr(f, path);
  LogEvent ev;
  EXPECT_FALSE(fr.next(&ev));
  ASSERT_EQ(fr.damages().size(), 1u);
  EXPECT_EQ(fr.damagedBytes(), 139);
  std::fclose(f);
  fs::remove(path);
}

TEST(LogIo, DataLengthLimitAndBytesLeft) {
  LogReaderOptions opt;
  opt.max_data = 100;
  const Bytes ok = event(0, 0, "A", Bytes(100, 1)), big = event(1, 0, "B", Bytes(101, 2));
  Read r = readMemory(cat({ok, big, e2}), opt);
  ASSERT_EQ(r.channels.size(), 2u);
  EXPECT_EQ(r.channels[0], "A");
  EXPECT_EQ(r.channels[1], "JOINT_STATE");
  ASSERT_EQ(r.damages.size(), 1u);
  EXPECT_EQ(r.damages[0].offset, static_cast<std::int64_t>(ok.size()));
  EXPECT_EQ(r.damages[0].skipped, static_cast<std::int64_t>(big.size()));
  // A data length past the end of the input is damage too (cut event).
  const Bytes past = event(1, 0, "JOINT_STATE", kData, -1, 1000);
  r = readMemory(cat({e0, past}));
  ASSERT_EQ(r.channels.size(), 1u);
  ASSERT_EQ(r.damages.size(), 1u);
  EXPECT_EQ(r.damages[0].offset, static_cast<std::int64_t>(e0.size()));
  EXPECT_NE(r.damages[0].what.find("cut"), std::string::npos);
}

TEST(LogIo, EventCutAtTheEnd) {
  const Bytes all = cat({e0, e1, e2});
  for (std::size_t keep : {std::size_t{1}, std::size_t{10}, std::size_t{28}, std::size_t{35}, e2.size() - 1}) {
    const Bytes b(all.begin(), all.end() - static_cast<long>(e2.size() - keep));
    const Read r = readMemory(b);
    ASSERT_EQ(r.channels.size(), 2u) << keep;
    ASSERT_EQ(r.damages.size(), 1u) << keep;
    EXPECT_EQ(r.damages[0].offset, static_cast<std::int64_t>(e0.size() + e1.size()));
    EXPECT_EQ(r.damages[0].skipped, static_cast<std::int64_t>(keep));
    EXPECT_NE(r.damages[0].what.find("cut at end of file"), std::string::npos) << r.damages[0].what;
  }
}

TEST(LogIo, GarbageMidFileIsSkippedAndCounted) {
  const Bytes garbage = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
  const Read r = readMemory(cat({e0, garbage, e1, e2}));
  ASSERT_EQ(r.channels.size(), 3u);
  EXPECT_EQ(r.timestamps, (std::vector<std::int64_t>{1000, 2000, 3000}));
  ASSERT_EQ(r.damages.size(), 1u);
  EXPECT_EQ(r.damages[0].offset, static_cast<std::int64_t>(e0.size()));
  EXPECT_EQ(r.damages[0].skipped, 11);
  EXPECT_EQ(r.damages[0].sync_words, 0);
  EXPECT_EQ(r.damages[0].what, "bad sync word");
  EXPECT_EQ(r.offsets[1], static_cast<std::int64_t>(e0.size() + 11));
}

TEST(LogIo, OneBadHeaderLosesThatEventOnly) {
  struct Case {
    Bytes bad;
    const char* what;
  };
  const std::vector<Case> cases = {
      {event(1, 0, "JOINT_STATE", kData, 0), "bad channel length 0"},
      {event(1, 0, "JOINT_STATE", kData, 0xffffffff), "bad channel length -1"},
      {event(1, 0, std::string(1025, 'A'), kData), "bad channel length 1025"},
      {event(1, 0, "JOINT_STATE", kData, -1, 0xfffffff0), "bad data length -16"},
      {event(1, 0, "JOINT\x01STATE", kData), "non-printable"},
      {event(1, 0, "JOINT_STATE", kData, -1, -1, 0xEDA1DA02), "bad sync word"},
  };
  for (const auto& c : cases) {
    const Read r = readMemory(cat({e0, c.bad, e2}));
    ASSERT_EQ(r.channels.size(), 2u) << c.what;
    EXPECT_EQ(r.timestamps[1], 3000) << c.what;
    ASSERT_EQ(r.damages.size(), 1u) << c.what;
    EXPECT_EQ(r.damages[0].offset, static_cast<std::int64_t>(e0.size())) << c.what;
    EXPECT_EQ(r.damages[0].skipped, static_cast<std::int64_t>(c.bad.size())) << c.what;
    EXPECT_NE(r.damages[0].what.find(c.what), std::string::npos) << r.damages[0].what;
  }
  // 1024 is the longest channel accepted.
  const Read r = readMemory(cat({e0, event(1, 0, std::string(1024, 'A'), kData), e2}));
  EXPECT_EQ(r.channels.size(), 3u);
  EXPECT_TRUE(r.damages.empty());
}

TEST(LogIo, ResyncSkipsSyncWordsWhoseHeaderDoesNotValidate) {
  // Garbage holding sync words: one with a bad channel length, one whose
  // event would run past the end of the input.  Neither is taken as an event.
  Bytes garbage = {9, 9};
  const Bytes fake1 = event(7, 7, "X", Bytes(3, 0), 5000);
  garbage.insert(garbage.end(), fake1.begin(), fake1.begin() + 28);
  const Bytes all = cat({e0, garbage, e1, event(9, 9, "TAIL", Bytes(5, 0), -1, 1 << 20)});
  const Read r = readMemory(all);
  ASSERT_EQ(r.channels.size(), 2u);
  EXPECT_EQ(r.channels[1], "CONTACT_TRUTH");
  ASSERT_EQ(r.damages.size(), 2u);
  EXPECT_EQ(r.damages[0].offset, static_cast<std::int64_t>(e0.size()));
  EXPECT_EQ(r.damages[0].skipped, static_cast<std::int64_t>(garbage.size()));
  EXPECT_EQ(r.damages[0].sync_words, 1);
  EXPECT_EQ(r.damages[1].offset, static_cast<std::int64_t>(e0.size() + garbage.size() + e1.size()));
  EXPECT_EQ(r.damages[1].skipped, 28 + 4 + 5);
  // A sync word inside an event's data is data, not an event.
  const Bytes inner = cat({Bytes{0xED, 0xA1, 0xDA, 0x01}, Bytes(30, 0)});
  const Read q = readMemory(cat({event(0, 0, "A", inner), e1}));
  EXPECT_EQ(q.channels.size(), 2u);
  EXPECT_TRUE(q.damages.empty());
}

TEST(LogIo, WriterReportsTheFileAndErrnoText) {
  LogWriter w("/dev/full");
  // Buffered: the failure comes from the write that flushes, here close().
  w.write(0, "JOINT_STATE", kData.data(), static_cast<std::int64_t>(kData.size()));
  EXPECT_EQ(w.events(), 1);
  try {
    w.close();
    FAIL() << "no error writing to /dev/full";
  } catch (const contactd::LogIoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/dev/full"), std::string::npos) << what;
    EXPECT_NE(what.find("No space left on device"), std::string::npos) << what;
  }
  EXPECT_EQ(w.events(), 0);
  EXPECT_THROW(w.write(0, "A", nullptr, 0), contactd::LogIoError);
  EXPECT_THROW(LogWriter("/nonexistent/dir/x.lcmlog"), contactd::LogIoError);
  EXPECT_THROW(w.write(0, "", nullptr, 0), contactd::LogIoError);
}

TEST(LogIo, WriterBuffersManyEventsAndLargeOnesAsLcmWritesThem) {
  // 3,000 small events (about 15 buffer flushes), one event larger than the
  // buffer between them and one that just fills it: the same bytes as
  // lcm::LogFile, and the file complete after flush() alone.
  const std::string ours = tempPath("many.lcmlog"), theirs = tempPath("many_lcm.lcmlog");
  const std::size_t cap = LogWriter::kWriterBuffer;
  std::vector<Bytes> data;
  for (int i = 0; i < 3000; ++i)
    data.push_back(Bytes(static_cast<std::size_t>(200 + i % 150), static_cast<std::uint8_t>(i)));
  data[1234] = Bytes(3 * cap + 17, 0xab);
  data[2345] = Bytes(cap - 28 - 11, 0xcd);  // header + "JOINT_STATE" + data = the buffer exactly
  LogWriter w(ours);
  std::int64_t bytes = 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    w.write(static_cast<std::int64_t>(i) * 1000, "JOINT_STATE", data[i].data(),
            static_cast<std::int64_t>(data[i].size()));
    bytes += 28 + 11 + static_cast<std::int64_t>(data[i].size());
  }
  EXPECT_EQ(w.events(), 3000);
  EXPECT_EQ(w.offset(), bytes);
  w.flush();
  {
    lcm::LogFile l(theirs, "w");
    for (std::size_t i = 0; i < data.size(); ++i) {
      lcm::LogEvent ev;
      ev.eventnum = 0;
      ev.timestamp = static_cast<std::int64_t>(i) * 1000;
      ev.channel = "JOINT_STATE";
      ev.datalen = static_cast<std::int32_t>(data[i].size());
      ev.data = data[i].data();
      ASSERT_EQ(l.writeEvent(&ev), 0);
    }
  }
  const Bytes b = fileBytes(ours);
  EXPECT_EQ(static_cast<std::int64_t>(b.size()), bytes);
  EXPECT_TRUE(b == fileBytes(theirs)) << "LogWriter's bytes differ from lcm::LogFile's";
  w.close();
  EXPECT_TRUE(fileBytes(ours) == b);
  fs::remove(ours);
  fs::remove(theirs);
}

TEST(LogIo, WriterTruncatesToTheLastWholeEventWhenAWriteFails) {
  // In a child: a 10,000-byte file size limit makes write() fail part-way (EFBIG).
  const std::string path = tempPath("limit.lcmlog");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit lim{10000, 10000};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    LogWriter w(path);
    const Bytes d(333, 7);
    try {
      for (int i = 0; i < 1000; ++i) w.write(i, "JOINT_STATE", d.data(), static_cast<std::int64_t>(d.size()));
    } catch (const contactd::LogIoError& e) {
      const std::string what = e.what();
      const bool named = what.find(path) != std::string::npos && what.find("File too large") != std::string::npos &&
                         what.find("truncated to 26 whole events") != std::string::npos;
      if (!named) std::fprintf(stderr, "message: %s\n", what.c_str());
      ::_exit(named && w.events() == 26 ? 0 : 3);
    }
    ::_exit(4);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const Bytes b = fileBytes(path);
  EXPECT_EQ(b.size(), 26u * (28 + 11 + 333));  // 26 whole events of 372 bytes; the 27th cut off
  const Read r = readMemory(b);
  EXPECT_EQ(r.channels.size(), 26u);
  EXPECT_TRUE(r.damages.empty());
  fs::remove(path);
}

// ---------------------------------------------------------------- replay

using contactd_test::defaultConfig;
using contactd_test::sourcePath;

TEST(ReplaySafety, DamageIsReportedSkippedAndCountedAndLaterSamplesProcessed) {
  const Bytes golden = fileBytes(sourcePath("tests/data/golden_in.lcmlog"));
  // Garbage after the first 600 events, and the event after it with a bad header.
  const Read g = readMemory(golden);
  ASSERT_GT(g.offsets.size(), 1000u);
  const auto at = static_cast<std::size_t>(g.offsets[600]);
  const auto next = static_cast<std::size_t>(g.offsets[601]);
  Bytes bad(golden.begin(), golden.begin() + static_cast<long>(at));
  const Bytes garbage(777, 0x33);
  bad.insert(bad.end(), garbage.begin(), garbage.end());
  Bytes broken(golden.begin() + static_cast<long>(at), golden.begin() + static_cast<long>(next));
  broken[20] = 0xff;  // channel length negative
  bad.insert(bad.end(), broken.begin(), broken.end());
  bad.insert(bad.end(), golden.begin() + static_cast<long>(next), golden.end());
  const std::string in = tempPath("damaged_in.lcmlog"), out = tempPath("damaged_out.lcmlog");
  writeFile(in, bad);
  std::vector<LogDamage> seen;
  contactd::ReplayOptions opt;
  opt.on_damage = [&](const LogDamage& d) { seen.push_back(d); };
  const auto r = contactd::runReplay(defaultConfig(), in, out, opt);
  ASSERT_EQ(r.damages.size(), 1u);  // garbage and the bad header next to it: one stretch
  EXPECT_EQ(seen.size(), 1u);
  EXPECT_EQ(r.damages[0].offset, static_cast<std::int64_t>(at));
  EXPECT_EQ(r.damaged_bytes, static_cast<std::int64_t>(777 + broken.size()));
  EXPECT_EQ(r.damaged_events, 1);
  EXPECT_EQ(r.events, static_cast<std::int64_t>(g.offsets.size()) - 1);
  EXPECT_EQ(r.input_bytes, static_cast<std::int64_t>(bad.size()));
  EXPECT_GT(r.counters.accepted, 1400);  // the samples after the damage too
  fs::remove(in);
  fs::remove(out);
}

TEST(ReplaySafety, UnusableFilesAreRefusedAndNothingIsWritten) {
  const std::string in = tempPath("safety_in.lcmlog"), link = tempPath("safety_link.lcmlog");
  fs::copy_file(sourcePath("tests/data/golden_in.lcmlog"), in, fs::copy_options::overwrite_existing);
  fs::remove(link);
  fs::create_hard_link(in, link);
  const Bytes before = fileBytes(in);
  contactd::ReplayOptions force;
  force.force = true;
  EXPECT_THROW(contactd::runReplay(defaultConfig(), in, in, force), contactd::ReplayUsageError);
  EXPECT_THROW(contactd::runReplay(defaultConfig(), in, link, force), contactd::ReplayUsageError);
  EXPECT_THROW(contactd::runReplay(defaultConfig(), fs::temp_directory_path().string(), tempPath("o.lcmlog")),
               contactd::ReplayUsageError);
  EXPECT_THROW(contactd::runReplay(defaultConfig(), "/dev/zero", tempPath("o.lcmlog")), contactd::ReplayUsageError);
  const std::string other = tempPath("safety_other.lcmlog");
  writeFile(other, Bytes{1, 2, 3});
  EXPECT_THROW(contactd::runReplay(defaultConfig(), in, other), contactd::ReplayUsageError);
  EXPECT_EQ(fileBytes(other), (Bytes{1, 2, 3}));
  EXPECT_TRUE(fileBytes(in) == before);
  EXPECT_FALSE(fs::exists(tempPath("o.lcmlog")));
  fs::remove(in);
  fs::remove(link);
  fs::remove(other);
}

TEST(ReplaySafety, AStopRequestEndsOnAWholeEventWithALastStatus) {
  const std::string out = tempPath("stopped.lcmlog");
  volatile std::sig_atomic_t stop = 0;
  contactd::ReplayOptions opt;
  opt.stop = &stop;
  int damages = 0;
  opt.on_damage = [&](const LogDamage&) { ++damages; };
  stop = 1;  // before the first event: only the last status is written
  const auto r = contactd::runReplay(defaultConfig(), sourcePath("tests/data/golden_in.lcmlog"), out, opt);
  EXPECT_TRUE(r.interrupted);
  EXPECT_EQ(r.events, 0);
  const Read got = readMemory(fileBytes(out));
  ASSERT_EQ(got.channels.size(), 1u);
  EXPECT_EQ(got.channels[0], defaultConfig().channels.status);
  EXPECT_TRUE(got.damages.empty());
  EXPECT_FALSE(fs::exists(out + ".partial"));
  EXPECT_EQ(damages, 0);
  fs::remove(out);
}

}  // namespace
