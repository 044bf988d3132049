// Proves the live path allocates nothing after start-up: Pipeline::onJointState
// over thousands of samples, contact-free and with the particle filter
// running, plus every kind of rejected input, under a heap counter.
//
// This executable replaces malloc/calloc/realloc/free (forwarding to glibc's
// __libc_* functions) and every global operator new, so C++, Eigen (which
// allocates with malloc) and C code are all counted; Eigen's own
// set_is_malloc_allowed(false) is set as well (EIGEN_RUNTIME_NO_MALLOC).

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>

#include <Eigen/Core>

#include "contactd/config.hpp"
#include "contactd/live.hpp"
#include "contactd/pipeline.hpp"
#include "contactd_testing/synthetic_scenario.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
inline void count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

#if defined(__SANITIZE_ADDRESS__)
// Under AddressSanitizer the allocator is ASan's: count through its hooks,
// which see malloc, calloc, realloc and every operator new alike.
// The sanitizer runtime's hook API (sanitizer/allocator_interface.h ships
// with clang, not with GCC's libasan headers; the symbol is in both runtimes).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void onAllocation(const volatile void*, std::size_t) { count(); }
void onFree(const volatile void*) {}
const bool g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(&onAllocation, &onFree) != 0;
}  // namespace
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
void* __libc_memalign(std::size_t, std::size_t);
}

extern "C" {
void* malloc(std::size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  count();
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
}

void* operator new(std::size_t n) {
  count();
  if (void* p = __libc_malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  count();
  return __libc_malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void* operator new(std::size_t n, std::align_val_t a) {
  count();
  if (void* p = __libc_memalign(static_cast<std::size_t>(a), n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }

#endif  // __SANITIZE_ADDRESS__

namespace {

/// Counts what it is given; allocates nothing.
class CountingSink : public contactd::Sink {
 public:
  explicit CountingSink(const contactd::Channels& ch) : ch_(ch) {}
  void publish(const std::string& channel, const std::uint8_t* data, int size, std::int64_t) override {
    ++messages;
    bytes += size;
    checksum += data[size - 1];
    if (channel == ch_.particles) ++particles;
    if (channel == ch_.status) ++statuses;
  }
  long messages = 0, bytes = 0, particles = 0, statuses = 0;
  unsigned checksum = 0;

 private:
  const contactd::Channels& ch_;
};

struct Bad {
  std::vector<std::uint8_t> bytes;
};

// The counter itself: C++, C and Eigen allocations are all seen.
TEST(PipelineMalloc, CounterSeesEveryKindOfAllocation) {
  g_allocations = 0;
  g_counting = true;
  int* p = new int(3);
  // Through a volatile pointer: a malloc/free pair that does not escape may be elided.
  void* volatile c = std::malloc(64);
  Eigen::MatrixXd* m = new Eigen::MatrixXd(20, 20);  // the object and Eigen's malloc of its data
  std::string s(100, 'x');
  g_counting = false;
  const long seen = g_allocations.load();
  delete m;
  std::free(c);
  delete p;
  EXPECT_GE(seen, 5) << s.size();
}

/// Runs the scenario (with a 0.1 s gap in the contact phase, which restarts
/// the residual and the filter) and rejected inputs through a pipeline;
/// counts the heap allocations after the warm-up.
/// With model_error, the detector's model-error term is on (a dense factor
/// over every regressor, friction and offset column: the largest it can be
/// for this robot).
void runMeasured(bool timed, bool model_error = false) {
  contactd::DaemonConfig cfg = contactd::loadConfig(std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus.yaml");
  if (model_error) {
    contact::ModelErrorConfig& me = cfg.estimator.detector.model_error;
    for (int c = 0; c < 70; ++c) me.columns.push_back(c);
    me.friction = me.offsets = true;
    const int p = me.size(7);
    me.factor = Eigen::MatrixXd::Zero(p, p);
    std::mt19937 rng(3);
    std::normal_distribution<double> g(0.0, 1e-5);
    for (int r = 0; r < p; ++r)
      for (int c = 0; c <= r; ++c) me.factor(r, c) = g(rng) + (r == c ? 1e-4 : 0.0);
  }
  contactd_testing::SyntheticConfig sc;
  sc.duration = 6.0;
  sc.onset = 2.0;
  const contactd_testing::SyntheticScenario scen(*cfg.model, *cfg.surfaces, sc);

  // Rejected inputs, mixed into the measured loop.
  const std::vector<std::uint8_t>& good = scen.encoded(0);
  std::vector<Bad> bad;
  bad.push_back({std::vector<std::uint8_t>(good.begin(), good.begin() + 30)});  // truncated
  bad.push_back({good});
  bad.back().bytes[0] ^= 0xff;  // fingerprint
  bad.push_back({good});
  bad.back().bytes[16] = 0xff;  // num_joints negative
  bad.push_back({good});
  bad.back().bytes[16] = 0x7f;  // num_joints huge
  bad.push_back({good});
  for (int i = 0; i < 8; ++i) bad.back().bytes[20 + i] = i == 0 ? 0x7f : (i == 1 ? 0xf8 : 0);  // q1 = NaN
  bad.push_back({good});  // utime 0: behind the stream
  for (int i = 8; i < 16; ++i) bad.back().bytes[i] = 0;

  CountingSink sink(cfg.channels);
  contactd::PipelineOptions options;
  if (timed) options.clock = &contactd::monotonicNanoseconds;  // as in live mode
  contactd::Pipeline pipeline(cfg, sink, options);
  const int warm_up = 100;
  for (int k = 0; k < warm_up; ++k)
    pipeline.onJointState(scen.encoded(k).data(), static_cast<int>(scen.encoded(k).size()));

  long processed = 0, active = 0, in_contact = 0, contact_free = 0, model_term = 0;
  g_allocations = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  g_counting = true;
  for (int k = warm_up; k < scen.size(); ++k) {
    if (k == 4000) k += 100;  // a gap longer than input.max_gap
    const auto& m = scen.encoded(k);
    pipeline.onJointState(m.data(), static_cast<int>(m.size()));
    ++processed;
    const auto& out = pipeline.lastOutput();
    active += out.cpf.active ? 1 : 0;
    in_contact += out.in_contact ? 1 : 0;
    contact_free += (!out.in_contact && !scen.truth(k).active) ? 1 : 0;
    model_term += out.sigma_model.size() == 7 && out.sigma_model.minCoeff() > 0.0 ? 1 : 0;
    if (k % 97 == 0) {
      const auto& b = bad[static_cast<std::size_t>(k / 97) % bad.size()].bytes;
      pipeline.onJointState(b.data(), static_cast<int>(b.size()));
    }
  }
  pipeline.publishStatus("stopping");
  g_counting = false;
  Eigen::internal::set_is_malloc_allowed(true);
  const long allocations = g_allocations.load();

  const auto& c = pipeline.counters();
  std::printf(
      "%s: measured %ld samples: %ld contact-free, %ld in contact, %ld with the filter active, %lld rejected, "
      "%ld messages (%ld particle, %ld status), resets %lld, heap allocations: %ld\n",
      timed ? "timed (live)" : "untimed (replay)", processed, contact_free, in_contact, active,
      static_cast<long long>(c.rejectedTotal()), sink.messages, sink.particles, sink.statuses,
      static_cast<long long>(c.resets), allocations);
  EXPECT_EQ(allocations, 0);
  // The run must have exercised what it claims to.
  if (model_error) {
    EXPECT_GT(model_term, 5000);
  }
  EXPECT_GT(contact_free, 1500);
  EXPECT_GT(active, 3000);
  EXPECT_GT(sink.particles, 10);
  EXPECT_GE(c.rejectedTotal(), static_cast<std::int64_t>(bad.size()));
  EXPECT_EQ(c.resets, 1);
  EXPECT_EQ(c.received, c.accepted + c.rejectedTotal());
}

TEST(PipelineMalloc, NoHeapAllocationAfterWarmUp) { runMeasured(false); }
TEST(PipelineMalloc, NoHeapAllocationAfterWarmUpTimed) { runMeasured(true); }
TEST(PipelineMalloc, NoHeapAllocationWithTheModelErrorTerm) { runMeasured(false, true); }

}  // namespace

// The authenticated input path: joint_state_v2_t with a MAC (two SHA-256
// passes per message), forged and unsigned messages, a second source.
TEST(PipelineMalloc, NoHeapAllocationOnTheAuthenticatedPath) {
  contactd::DaemonConfig cfg = contactd::loadConfig(std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus.yaml");
  const std::string key = "a shared key of thirty-two bytes";
  cfg.input.auth_key.assign(key.begin(), key.end());
  const contactd::MessageAuthenticator auth(cfg.input.auth_key, cfg.channels.joint_state);
  contactd_testing::SyntheticConfig sc;
  sc.duration = 3.0;
  sc.onset = 1.0;
  const contactd_testing::SyntheticScenario scen(*cfg.model, *cfg.surfaces, sc);
  std::vector<std::vector<std::uint8_t>> good, forged, other;
  for (int k = 0; k < scen.size(); ++k) {
    good.push_back(contactd_testing::encodedV2(scen, k, 9, k + 1, &auth));
    forged.push_back(good.back());
    forged.back()[30] ^= 1;
    other.push_back(contactd_testing::encodedV2(scen, k, 10, k + 1, &auth));
  }
  CountingSink sink(cfg.channels);
  contactd::Pipeline pipeline(cfg, sink);
  const int warm_up = 100;
  for (int k = 0; k < warm_up; ++k) pipeline.onJointState(good[k].data(), static_cast<int>(good[k].size()), k * 1000);
  g_allocations = 0;
  g_counting = true;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = warm_up; k < scen.size(); ++k) {
    const std::int64_t recv = k * 1000;
    pipeline.onJointState(good[k].data(), static_cast<int>(good[k].size()), recv);
    pipeline.onJointState(forged[k].data(), static_cast<int>(forged[k].size()), recv);
    pipeline.onJointState(other[k].data(), static_cast<int>(other[k].size()), recv);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
  const auto& c = pipeline.counters();
  EXPECT_EQ(c.accepted, scen.size());
  EXPECT_EQ(c.rejected[static_cast<std::size_t>(contactd::RejectReason::kAuth)], scen.size() - warm_up);
  EXPECT_EQ(c.rejected[static_cast<std::size_t>(contactd::RejectReason::kOtherSource)], scen.size() - warm_up);
  EXPECT_TRUE(pipeline.lastOutput().cpf.active);
}

// The surface queries (mesh_surface.hpp promises none allocates): 100,000
// mixed closest-point, signed-distance, line and sampling queries.
TEST(PipelineMalloc, SurfaceQueriesAllocateNothing) {
  const contactd::DaemonConfig cfg = contactd::loadConfig(std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus.yaml");
  const contact::LinkSurfaces& s = *cfg.surfaces;
  std::mt19937_64 rng(5);
  auto u = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  contact::SurfacePoint sp;
  contact::LineHit hits[8];
  double checksum = 0.0;
  g_allocations = 0;
  g_counting = true;
  for (int q = 0; q < 100000; ++q) {
    const int link = q % s.numLinks();
    if (!s.hasSurface(link)) continue;
    const contact::Vec3 p(0.3 * u() - 0.15, 0.3 * u() - 0.15, 0.3 * u() - 0.15);
    switch (q % 4) {
      case 0:
        if (s.closestPoint(link, p, &sp)) checksum += sp.point.x();
        break;
      case 1:
        checksum += s.signedDistance(link, p);
        break;
      case 2:
        checksum += s.intersectLine(link, p, contact::Vec3(u() - 0.5, u() - 0.5, u() - 0.5), hits, 8);
        break;
      default:
        checksum += s.samplePoint(link, u(), u(), u()).point.z();
    }
  }
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_TRUE(std::isfinite(checksum));
}
