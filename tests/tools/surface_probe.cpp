// Test and benchmark helper: area-uniform random points on a link's
// touchable surface, from the core's surface adapter (hidden faces excluded).
//   surface_probe URDF LINK_NAME COUNT SEED
// prints COUNT lines "x y z nx ny nz" (link frame, outward normal).
//   surface_probe URDF --batch
// reads lines "LINK_NAME COUNT SEED" from stdin and prints for each what
// `surface_probe URDF LINK_NAME COUNT SEED` prints (the same points), with
// the model and meshes loaded once (bench/accuracy.py draws one point per
// seed for each of its random cases).
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <random>
#include <sstream>
#include <string>

#include "contact/mesh_surface.hpp"

namespace {

// The points of one request; false (with a message) for a link without a surface.
bool probe(const contact::RobotModel& model, const contact::LinkSurfaces& surfaces, const std::string& name, int count,
           unsigned long long seed) {
  const int link = model.linkIndex(name);
  if (link < 0 || !surfaces.hasSurface(link)) {
    std::fprintf(stderr, "surface_probe: no moving link '%s' with a surface\n", name.c_str());
    return false;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < count; ++i) {
    const double u0 = u(rng), u1 = u(rng), u2 = u(rng);
    const contact::SurfacePoint sp = surfaces.samplePoint(link, u0, u1, u2);
    std::printf("%.9g %.9g %.9g %.9g %.9g %.9g\n", sp.point.x(), sp.point.y(), sp.point.z(), sp.normal.x(),
                sp.normal.y(), sp.normal.z());
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const bool batch = argc == 3 && std::string(argv[2]) == "--batch";
  if (argc != 5 && !batch) {
    std::fprintf(stderr, "usage: surface_probe URDF LINK_NAME COUNT SEED\n       surface_probe URDF --batch\n");
    return 2;
  }
  try {
    const contact::RobotModel model = contact::loadUrdf(argv[1]);
    const contact::LinkSurfaces surfaces(model);
    if (!batch) {
      return probe(model, surfaces, argv[2], std::atoi(argv[3]), std::strtoull(argv[4], nullptr, 10)) ? 0 : 2;
    }
    std::string line;
    for (int number = 1; std::getline(std::cin, line); ++number) {
      std::istringstream in(line);
      std::string name, rest;
      int count = 0;
      unsigned long long seed = 0;
      if (!(in >> name >> count >> seed) || (in >> rest) || count < 0) {
        std::fprintf(stderr, "surface_probe: stdin line %d: expected 'LINK_NAME COUNT SEED', got '%s'\n", number,
                     line.c_str());
        return 2;
      }
      if (!probe(model, surfaces, name, count, seed)) return 2;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "surface_probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
