// Time per LinkSurfaces query on the LWR4+ links 3 (1724 triangles) and 6
// (3680 triangles).  Query points are surface points moved along the normal
// by a uniform offset within +-5 cm (the second argument, mm; +-5 mm is the
// particle filter's usual case), inside and outside.  Each benchmark is
// repeated; the median is the figure to quote.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "contact/mesh_surface.hpp"
#include "contact/robot_model.hpp"

namespace contact {
namespace {

constexpr int kQueries = 4096;  // cycled through, so the cache sees a spread of the mesh

struct Fixture {
  RobotModel model = loadUrdf(std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/lwr4plus.urdf");
  LinkSurfaces surfaces{model};
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

/// Points near link b's surface: a surface point moved along its normal by a
/// uniform offset in [-max_offset, max_offset] m.
std::vector<Vec3> nearPoints(int b, double max_offset, unsigned seed) {
  const LinkSurfaces& s = fixture().surfaces;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<Vec3> pts;
  for (int i = 0; i < kQueries; ++i) {
    const SurfacePoint p = s.samplePoint(b, U(rng), U(rng), U(rng));
    pts.push_back(p.point + max_offset * (2.0 * U(rng) - 1.0) * p.normal);
  }
  return pts;
}

std::string label(const benchmark::State& state, const LinkSurfaces& s) {
  const int b = static_cast<int>(state.range(0));
  return "link " + std::to_string(b + 1) + " (" + std::to_string(s.numTriangles(b)) + " triangles), within " +
         std::to_string(state.range(1)) + " mm";
}

std::vector<Vec3> directions(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Vec3> d;
  for (int i = 0; i < kQueries; ++i) d.push_back(Vec3(g(rng), g(rng), g(rng)).normalized());
  return d;
}

void closestPoint(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  const LinkSurfaces& s = fixture().surfaces;
  const std::vector<Vec3> pts = nearPoints(b, 1e-3 * static_cast<double>(state.range(1)), 1);
  std::size_t i = 0;
  SurfacePoint sp;
  for (auto _ : state) {
    s.closestPoint(b, pts[i], &sp);
    benchmark::DoNotOptimize(sp);
    i = (i + 1) % pts.size();
  }
  state.SetLabel(label(state, s));
}

void closestTouchablePoint(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  const LinkSurfaces& s = fixture().surfaces;
  const std::vector<Vec3> pts = nearPoints(b, 1e-3 * static_cast<double>(state.range(1)), 2);
  std::size_t i = 0;
  SurfacePoint sp;
  for (auto _ : state) {
    s.closestTouchablePoint(b, pts[i], &sp);
    benchmark::DoNotOptimize(sp);
    i = (i + 1) % pts.size();
  }
  state.SetLabel(label(state, s));
}

/// The particle filter's query: a surface point moved by a random-walk step
/// of range(1) mm per axis (its std), with the point's triangle as the hint.
void closestTouchablePointHinted(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  const LinkSurfaces& s = fixture().surfaces;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1e-3 * static_cast<double>(state.range(1)));
  std::vector<Vec3> pts;
  std::vector<int> hint;
  const bool use_hint = state.range(2) != 0;
  while (static_cast<int>(pts.size()) < kQueries) {
    const SurfacePoint p = s.samplePoint(b, U(rng), U(rng), U(rng));
    pts.push_back(p.point + Vec3(g(rng), g(rng), g(rng)));
    hint.push_back(use_hint ? p.triangle : -1);
  }
  std::size_t i = 0;
  SurfacePoint sp;
  for (auto _ : state) {
    s.closestTouchablePoint(b, pts[i], hint[i], &sp);
    benchmark::DoNotOptimize(sp);
    i = (i + 1) % pts.size();
  }
  state.SetLabel(label(state, s) + (use_hint ? ", hint: the start's triangle" : ", no hint"));
}

void signedDistance(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  const LinkSurfaces& s = fixture().surfaces;
  const std::vector<Vec3> pts = nearPoints(b, 1e-3 * static_cast<double>(state.range(1)), 3);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.signedDistance(b, pts[i]));
    i = (i + 1) % pts.size();
  }
  state.SetLabel(label(state, s));
}

void intersectLine(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  const LinkSurfaces& s = fixture().surfaces;
  const std::vector<Vec3> pts = nearPoints(b, 1e-3 * static_cast<double>(state.range(1)), 4);
  const std::vector<Vec3> dirs = directions(5);
  std::size_t i = 0;
  LineHit hits[16];
  std::int64_t total = 0;
  for (auto _ : state) {
    const int n = s.intersectLine(b, pts[i], dirs[i], hits, 16);
    benchmark::DoNotOptimize(hits);
    total += n;
    i = (i + 1) % pts.size();
  }
  state.counters["hits/line"] = benchmark::Counter(static_cast<double>(total) / state.iterations());
  state.SetLabel(label(state, s));
}

void samplePoint(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  const LinkSurfaces& s = fixture().surfaces;
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (auto _ : state) {
    // The variates are part of what a particle filter pays per sample.
    benchmark::DoNotOptimize(s.samplePoint(b, U(rng), U(rng), U(rng)));
  }
  state.SetLabel("link " + std::to_string(b + 1));
}

void construct(benchmark::State& state) {
  const RobotModel& model = fixture().model;
  for (auto _ : state) {
    LinkSurfaces s(model);
    benchmark::DoNotOptimize(&s);
  }
}

// Arguments: link (2 = link 3, 5 = link 6), largest offset from the surface, mm.
#define CONTACT_MESH_BENCH(fn)     \
  BENCHMARK(fn)                    \
      ->Args({2, 50})              \
      ->Args({5, 50})              \
      ->Args({2, 5})               \
      ->Args({5, 5})               \
      ->Repetitions(5)             \
      ->ReportAggregatesOnly(true) \
      ->Unit(benchmark::kMicrosecond)

CONTACT_MESH_BENCH(closestPoint);
CONTACT_MESH_BENCH(closestTouchablePoint);
BENCHMARK(closestTouchablePointHinted)
    ->Args({2, 2, 0})
    ->Args({2, 2, 1})
    ->Args({5, 2, 0})
    ->Args({5, 2, 1})
    ->Repetitions(5)
    ->ReportAggregatesOnly(true)
    ->Unit(benchmark::kMicrosecond);
CONTACT_MESH_BENCH(signedDistance);
CONTACT_MESH_BENCH(intersectLine);
BENCHMARK(samplePoint)->Arg(2)->Arg(5)->Repetitions(5)->ReportAggregatesOnly(true)->Unit(benchmark::kMicrosecond);
BENCHMARK(construct)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace contact
