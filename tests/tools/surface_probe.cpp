// Test and benchmark helper: area-uniform random points on a link's
// touchable surface, from the core's surface adapter (hidden faces excluded).
//   surface_probe URDF LINK_NAME COUNT SEED
// prints COUNT lines "x y z nx ny nz" (link frame, outward normal).
#include <cstdio>
#include <cstdlib>
#include <random>

#include "contact/mesh_surface.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: surface_probe URDF LINK_NAME COUNT SEED\n");
    return 2;
  }
  try {
    const contact::RobotModel model = contact::loadUrdf(argv[1]);
    const contact::LinkSurfaces surfaces(model);
    const int link = model.linkIndex(argv[2]);
    if (link < 0 || !surfaces.hasSurface(link)) {
      std::fprintf(stderr, "surface_probe: no moving link '%s' with a surface\n", argv[2]);
      return 2;
    }
    std::mt19937_64 rng(std::strtoull(argv[4], nullptr, 10));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const int count = std::atoi(argv[3]);
    for (int i = 0; i < count; ++i) {
      const double u0 = u(rng), u1 = u(rng), u2 = u(rng);
      const contact::SurfacePoint sp = surfaces.samplePoint(link, u0, u1, u2);
      std::printf("%.9g %.9g %.9g %.9g %.9g %.9g\n", sp.point.x(), sp.point.y(), sp.point.z(), sp.normal.x(),
                  sp.normal.y(), sp.normal.z());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "surface_probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
