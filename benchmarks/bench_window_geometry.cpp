// Micro-benchmark of the exact sphere-box volume (compute_intruder_window/
// window_geometry.h), no LIGGGHTS needed: the mean time per call of volume() for
// grains near a corner, an edge, one face of the box, inside and outside it, and the
// worst case, a box whose faces are nearly symmetric about the grain (relative gap
// 1e-6), so that pairs of breakpoints nearly coincide and the pieces are graded.
// A LIGGGHTS compute calls it for every grain near the window (~1000 per evaluation);
// most are inside or outside. (Formerly the unit test SphereBox.Timing: a timing is a
// measurement, not a test.)
//
// Built with the project (cmake --build build --target bench_window_geometry):
//   build/bench_window_geometry [calls per case, default 2000]
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "window_geometry.h"

using namespace intruder;
using clock_type = std::chrono::steady_clock;

namespace {

struct Box {
  std::array<double, 3> lo, hi;
};

double volume(const std::array<double, 3>& c, double r, const Box& b) {
  return sphere_box_volume(c.data(), r, b.lo.data(), b.hi.data());
}

double sink = 0;  // keeps the calls from being optimised away

double us_per_call(const std::vector<std::array<double, 3>>& centres, const Box& b, int repeats) {
  const auto t0 = clock_type::now();
  for (int rep = 0; rep < repeats; ++rep)
    for (const auto& c : centres) sink += volume(c, 1.0, b);
  const double us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
  return us / (double(repeats) * centres.size());
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 2000;
  if (n < 1) {
    std::fprintf(stderr, "usage: %s [calls per case >= 1]\n", argv[0]);
    return 2;
  }
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-1, 1);
  const Box box{{0, 0, 0}, {10, 10, 10}};  // grain radius 1
  std::vector<std::array<double, 3>> corner, edge, face, inside, outside;
  for (int i = 0; i < n; ++i) {
    corner.push_back({0.6 * u(rng), 0.6 * u(rng), 0.6 * u(rng)});  // near the corner (0,0,0)
    edge.push_back({0.6 * u(rng), 0.6 * u(rng), 5 + u(rng)});      // near the edge x = y = 0
    face.push_back({0.9 * u(rng), 5 + u(rng), 5 + u(rng)});        // near the face x = 0
    inside.push_back({5 + u(rng), 5 + u(rng), 5 + u(rng)});
    outside.push_back({-5 + u(rng), 5 + u(rng), 5 + u(rng)});
  }
  std::printf("us per call (mean of %d calls x 5):\n", n);
  std::printf("  corner  %.4f\n", us_per_call(corner, box, 5));
  std::printf("  edge    %.4f\n", us_per_call(edge, box, 5));
  std::printf("  face    %.4f\n", us_per_call(face, box, 5));
  std::printf("  inside  %.4f\n", us_per_call(inside, box, 5));
  std::printf("  outside %.4f\n", us_per_call(outside, box, 5));
  double total_us = 0;
  for (int i = 0; i < n; ++i) {
    const std::array<double, 3> c{0.5 + 0.1 * u(rng), 0.6 + 0.1 * u(rng), 0.7};
    const Box b{{c[0] - 0.5 * (1 - 1e-6), c[1] - 0.6, c[2] - 0.7 * (1 - 1e-6)},
                {c[0] + 0.5, c[1] + 0.6 * (1 - 1e-6), c[2] + 0.7}};
    const auto t0 = clock_type::now();
    sink += volume(c, 1.0, b);
    total_us += std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
  }
  std::printf("  nearly symmetric box %.4f\n", total_us / n);
  return sink >= 0 ? 0 : 1;
}
