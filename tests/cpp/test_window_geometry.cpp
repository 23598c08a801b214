// Geometry of the measurement window (compute_intruder_window/window_geometry.h):
// disc-rectangle areas and sphere-box volumes against closed forms, sum rules
// and an independent long-double integration; Froude number; free surface.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "window_geometry.h"

using namespace intruder;

namespace {

const double kPi = 3.14159265358979323846;
const double kBig = 1e3;  // a face far outside every sphere used here

double sphere_volume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }
double cap(double r, double h) { return kPi * h * h * (3.0 * r - h) / 3.0; }
// circular segment of a disc of radius rho beyond a chord at distance d, |d| <= rho
double segment(double rho, double d) {
  const double s = std::sqrt((rho - d) * (rho + d));  // half chord, no cancellation
  return rho * rho * std::atan2(s, d) - d * s;
}

struct Box {
  std::array<double, 3> lo, hi;
};

double volume(const std::array<double, 3>& c, double r, const Box& b) {
  return sphere_box_volume(c.data(), r, b.lo.data(), b.hi.data());
}

// ---------------------------------------------------------------------------
// Independent reference, in long double: slices normal to x (the code under
// test slices along whichever axis gives the fewest pieces, in the polar
// angle), each section's area from the chord lengths along z integrated in
// closed form over y (not from the quadrant formula), and an adaptive
// 12-point Gauss-Legendre rule in x itself (no change of variables), on a
// uniform subdivision of the intervals between the section's breakpoints.
// Checked against 30-digit mpmath integrations: agrees to the rounding of
// the double result.
// ---------------------------------------------------------------------------
using ld = long double;

// antiderivative of sqrt(rho^2 - y^2)
ld chord_primitive(ld rho, ld y) {
  const ld s = std::sqrt(std::max<ld>(0, (rho - y) * (rho + y)));
  return 0.5L * (y * s + rho * rho * std::atan2(y, s));
}

// area of the disc (origin, rho) n [ylo, yhi] x [zlo, zhi] as
// int_{ylo}^{yhi} |[zlo, zhi] n [-s(y), s(y)]| dy
ld section_area(ld rho, ld ylo, ld yhi, ld zlo, ld zhi) {
  if (!(rho > 0)) return 0;
  ylo = std::max(ylo, -rho);
  yhi = std::min(yhi, rho);
  if (!(yhi > ylo)) return 0;
  std::vector<ld> y = {ylo, yhi};
  for (ld zf : {zlo, zhi}) {
    if (std::fabs(zf) < rho) {
      const ld yb = std::sqrt((rho - zf) * (rho + zf));
      for (ld v : {-yb, yb})
        if (v > ylo && v < yhi) y.push_back(v);
    }
  }
  std::sort(y.begin(), y.end());
  ld area = 0;
  for (std::size_t i = 0; i + 1 < y.size(); ++i) {
    const ld y0 = y[i], y1 = y[i + 1];
    if (!(y1 > y0)) continue;
    const ld ym = 0.5L * (y0 + y1);
    const ld sm = std::sqrt((rho - ym) * (rho + ym));
    const bool top_is_circle = sm < zhi, bottom_is_circle = -sm > zlo;
    const ld top = top_is_circle ? sm : zhi, bottom = bottom_is_circle ? -sm : zlo;
    if (!(top > bottom)) continue;
    const ld circle = chord_primitive(rho, y1) - chord_primitive(rho, y0);
    const ld dy = y1 - y0;
    area += (top_is_circle ? circle : zhi * dy) - (bottom_is_circle ? -circle : zlo * dy);
  }
  return area;
}

struct RefRule {
  static constexpr int n = 12;
  ld x[n], w[n];
  RefRule() {
    for (int i = 0; i < n; ++i) {
      ld z = std::cos(3.14159265358979323846264338327950288L * (i + 0.75L) / (n + 0.5L)), dp = 0;
      for (int it = 0; it < 100; ++it) {
        ld p0 = 1, p1 = z;
        for (int k = 2; k <= n; ++k) {
          const ld p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = n * (z * p1 - p0) / (z * z - 1);
        const ld dz = p1 / dp;
        z -= dz;
        if (std::fabs(dz) < 1e-21L) break;
      }
      x[i] = z;
      w[i] = 2 / ((1 - z * z) * dp * dp);
    }
  }
};

struct Reference {
  ld r;
  ld ylo, yhi, zlo, zhi;
  ld tol;
  const RefRule& rule() const {
    static const RefRule g;
    return g;
  }
  ld f(ld x) const {
    const ld rho2 = (r - x) * (r + x);
    return rho2 > 0 ? section_area(std::sqrt(rho2), ylo, yhi, zlo, zhi) : 0;
  }
  ld gauss(ld a, ld b) const {
    const ld c = 0.5L * (a + b), d = 0.5L * (b - a);
    ld s = 0;
    for (int i = 0; i < RefRule::n; ++i) s += rule().w[i] * f(c + d * rule().x[i]);
    return s * d;
  }
  ld adapt(ld a, ld b, ld whole, int depth) const {
    const ld m = 0.5L * (a + b);
    const ld l = gauss(a, m), rr = gauss(m, b);
    if (depth == 0 || std::fabs(l + rr - whole) <= tol) return l + rr;
    return adapt(a, m, l, depth - 1) + adapt(m, b, rr, depth - 1);
  }
};

double reference_volume(const std::array<double, 3>& c, double r, const Box& b) {
  Reference ref{r,
                static_cast<ld>(b.lo[1]) - c[1],
                static_cast<ld>(b.hi[1]) - c[1],
                static_cast<ld>(b.lo[2]) - c[2],
                static_cast<ld>(b.hi[2]) - c[2],
                1e-20L * r * r * r};
  const ld x0 = std::max<ld>(static_cast<ld>(b.lo[0]) - c[0], -r);
  const ld x1 = std::min<ld>(static_cast<ld>(b.hi[0]) - c[0], r);
  if (!(x1 > x0)) return 0;
  // Split x where the section can change form (rho(x) equal to the distance
  // from the axis to a face line or an edge of the section's rectangle), so
  // that a piece never holds a sliver of support that all nodes miss, and
  // subdivide each piece uniformly so that no coarse estimate agrees with its
  // halves by accident.
  std::vector<ld> pts = {x0, x1};
  const ld ys[2] = {ref.ylo, ref.yhi}, zs[2] = {ref.zlo, ref.zhi};
  std::vector<ld> d2;
  for (int i = 0; i < 2; ++i) {
    d2.push_back(ys[i] * ys[i]);
    d2.push_back(zs[i] * zs[i]);
    for (int j = 0; j < 2; ++j) d2.push_back(ys[i] * ys[i] + zs[j] * zs[j]);
  }
  for (ld q : d2)
    if (q < ref.r * ref.r)
      for (ld x : {-std::sqrt(ref.r * ref.r - q), std::sqrt(ref.r * ref.r - q)})
        if (x > x0 && x < x1) pts.push_back(x);
  std::sort(pts.begin(), pts.end());
  const int n0 = 16;
  ld sum = 0;
  for (std::size_t k = 0; k + 1 < pts.size(); ++k)
    for (int i = 0; i < n0; ++i) {
      const ld a = pts[k] + (pts[k + 1] - pts[k]) * i / n0;
      const ld e = pts[k] + (pts[k + 1] - pts[k]) * (i + 1) / n0;
      sum += ref.adapt(a, e, ref.gauss(a, e), 50);
    }
  return static_cast<double>(sum);
}

// a box around c with the corner at p in each octant, faces elsewhere far away
Box octant_box(const std::array<double, 3>& p, int octant) {
  Box b;
  for (int k = 0; k < 3; ++k) {
    if (octant >> k & 1) {
      b.lo[k] = p[k];
      b.hi[k] = kBig;
    } else {
      b.lo[k] = -kBig;
      b.hi[k] = p[k];
    }
  }
  return b;
}

// for RecordProperty: std::to_string prints 1e-16 as 0.000000
std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

std::array<double, 3> permute(const std::array<double, 3>& v, const std::array<int, 3>& perm) {
  return {v[perm[0]], v[perm[1]], v[perm[2]]};
}

}  // namespace

// ---------------------------------------------------------------------------
// disc_rectangle_area
// ---------------------------------------------------------------------------

TEST(DiscRectangle, DiscInsideRectangleIsDisc) {
  EXPECT_DOUBLE_EQ(disc_rectangle_area(0.3, -0.2, 0.5, -1, 1, -1, 1), kPi * 0.25);
  // touching the edges from inside
  EXPECT_DOUBLE_EQ(disc_rectangle_area(0, 0, 1, -1, 1, -1, 1), kPi);
}

TEST(DiscRectangle, RectangleInsideDiscIsRectangle) {
  EXPECT_DOUBLE_EQ(disc_rectangle_area(0, 0, 1, -0.5, 0.6, -0.7, 0.1), 1.1 * 0.8);
  // a tiny rectangle: exact, no cancellation between the quadrant areas
  const double x0 = 0.1, x1 = 0.1 + 1e-9, y0 = 0.2, y1 = 0.2 + 1e-9;
  EXPECT_DOUBLE_EQ(disc_rectangle_area(0, 0, 1, x0, x1, y0, y1), (x1 - x0) * (y1 - y0));
}

TEST(DiscRectangle, DisjointEmptyOrZeroRadiusIsZero) {
  EXPECT_EQ(disc_rectangle_area(0, 0, 1, 1.0, 2.0, -1, 1), 0.0);        // touching an edge
  EXPECT_EQ(disc_rectangle_area(0, 0, 1, 0.8, 2.0, 0.8, 2.0), 0.0);     // near a corner
  EXPECT_EQ(disc_rectangle_area(0, 0, 1, 0.5, 0.5, -1, 1), 0.0);        // zero width
  EXPECT_EQ(disc_rectangle_area(0, 0, 1, 0.5, 0.2, -1, 1), 0.0);        // inverted
  EXPECT_EQ(disc_rectangle_area(0, 0, 0, -1, 1, -1, 1), 0.0);           // rho = 0
  EXPECT_EQ(disc_rectangle_area(0, 0, -1, -1, 1, -1, 1), 0.0);          // rho < 0
}

TEST(DiscRectangle, HalfPlaneCutIsCircularSegment) {
  const double rho = 1.7, cx = 0.4, cy = -2.0;
  for (double f : {-0.999999, -0.7, -0.3, 0.0, 0.2, 0.5, 0.9, 0.999999}) {
    const double d = f * rho;
    const double seg = segment(rho, d);
    // right of x = cx + d, and the same with the cut along each other edge
    EXPECT_NEAR(disc_rectangle_area(cx, cy, rho, cx + d, 10, -10, 10), seg, 1e-15 * kPi * rho * rho)
        << d;
    EXPECT_NEAR(disc_rectangle_area(cx, cy, rho, -10, cx - d, -10, 10), seg, 1e-15 * kPi * rho * rho);
    EXPECT_NEAR(disc_rectangle_area(cx, cy, rho, -10, 10, cy + d, 10), seg, 1e-15 * kPi * rho * rho);
    EXPECT_NEAR(disc_rectangle_area(cx, cy, rho, -10, 10, -10, cy - d), seg, 1e-15 * kPi * rho * rho);
  }
}

TEST(DiscRectangle, QuadrantThroughCentreIsQuarterDisc) {
  const double rho = 0.8, cx = 1.5, cy = 2.5;
  const double q = kPi * rho * rho / 4;
  EXPECT_NEAR(disc_rectangle_area(cx, cy, rho, cx, 9, cy, 9), q, 1e-15);
  EXPECT_NEAR(disc_rectangle_area(cx, cy, rho, -9, cx, cy, 9), q, 1e-15);
  EXPECT_NEAR(disc_rectangle_area(cx, cy, rho, -9, cx, -9, cy), q, 1e-15);
  EXPECT_NEAR(disc_rectangle_area(cx, cy, rho, cx, 9, -9, cy), q, 1e-15);
}

TEST(DiscRectangle, FourQuadrantsSumToDisc) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.3, 1.3);
  const double rho = 1.0;
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    const double px = u(rng), py = u(rng);
    const double sum = disc_rectangle_area(0, 0, rho, px, 5, py, 5) +
                       disc_rectangle_area(0, 0, rho, -5, px, py, 5) +
                       disc_rectangle_area(0, 0, rho, -5, px, -5, py) +
                       disc_rectangle_area(0, 0, rho, px, 5, -5, py);
    worst = std::max(worst, std::fabs(sum - kPi) / kPi);
  }
  EXPECT_LT(worst, 2e-15);
}

TEST(DiscRectangle, MatchesChordIntegration) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  double worst = 0;
  for (int i = 0; i < 5000; ++i) {
    double x0 = u(rng), x1 = u(rng), y0 = u(rng), y1 = u(rng);
    if (x0 > x1) std::swap(x0, x1);
    if (y0 > y1) std::swap(y0, y1);
    const double got = disc_rectangle_area(0, 0, 1.0, x0, x1, y0, y1);
    const double want = static_cast<double>(section_area(1.0L, x0, x1, y0, y1));
    worst = std::max(worst, std::fabs(got - want) / kPi);
  }
  RecordProperty("disc_max_error_over_disc_area", sci(worst));
  EXPECT_LT(worst, 2e-15);
}

// ---------------------------------------------------------------------------
// sphere_box_volume: fast paths
// ---------------------------------------------------------------------------

TEST(SphereBox, InsideIsSphereVolume) {
  const std::array<double, 3> c{0.1, -0.2, 0.3};
  const double r = 0.25;
  EXPECT_DOUBLE_EQ(volume(c, r, {{-1, -1, -1}, {1, 1, 1}}), sphere_volume(r));
  // touching all six faces from inside
  EXPECT_DOUBLE_EQ(volume(c, r, {{c[0] - r, c[1] - r, c[2] - r}, {c[0] + r, c[1] + r, c[2] + r}}),
                   sphere_volume(r));
}

TEST(SphereBox, OutsideIsZero) {
  const std::array<double, 3> c{0, 0, 0};
  const double r = 1.0;
  EXPECT_EQ(volume(c, r, {{1.0, -5, -5}, {2, 5, 5}}), 0.0);    // tangent to a face
  EXPECT_EQ(volume(c, r, {{-5, -5, -3}, {5, 5, -1.5}}), 0.0);  // beyond a face
  // beyond an edge and a corner, although inside the bounding cube
  EXPECT_EQ(volume(c, r, {{0.75, 0.75, -5}, {2, 2, 5}}), 0.0);
  EXPECT_EQ(volume(c, r, {{0.6, 0.6, 0.6}, {2, 2, 2}}), 0.0);
}

TEST(SphereBox, EmptyDegenerateOrZeroRadiusIsZero) {
  const std::array<double, 3> c{0, 0, 0};
  EXPECT_EQ(volume(c, 1.0, {{-1, -1, 0.2}, {1, 1, 0.2}}), 0.0);
  EXPECT_EQ(volume(c, 1.0, {{-1, 1, -1}, {1, -1, 1}}), 0.0);
  EXPECT_EQ(volume(c, 0.0, {{-1, -1, -1}, {1, 1, 1}}), 0.0);
  EXPECT_EQ(volume(c, -1.0, {{-1, -1, -1}, {1, 1, 1}}), 0.0);
  EXPECT_EQ(volume(c, std::nan(""), {{-1, -1, -1}, {1, 1, 1}}), 0.0);
}

TEST(SphereBox, BoxInsideSphereIsBoxVolume) {
  const std::array<double, 3> c{1, 2, 3};
  const double r = 2.0;
  EXPECT_DOUBLE_EQ(volume(c, r, {{0.5, 1.2, 2.9}, {1.7, 2.4, 3.6}}), 1.2 * 1.2 * 0.7);
  // a cube of half-side r/sqrt(3): its corners are on the sphere
  const double s = r / std::sqrt(3.0) * (1 - 1e-15);
  EXPECT_DOUBLE_EQ(volume(c, r, {{1 - s, 2 - s, 3 - s}, {1 + s, 2 + s, 3 + s}}), 8 * s * s * s);
}

TEST(SphereBox, OneFaceIsCap) {
  const std::array<double, 3> c{0.2, -0.1, 0.4};
  const double r = 0.7;
  for (double f : {1e-9, 1e-4, 0.1, 0.5, 1.0, 1.3, 1.9, 2.0 - 1e-6}) {
    const double h = f * r;  // height of the part beyond the face
    const double want = sphere_volume(r) - cap(r, h);
    for (int k = 0; k < 3; ++k) {
      Box below{{-kBig, -kBig, -kBig}, {kBig, kBig, kBig}};
      below.hi[k] = c[k] + r - h;
      Box above{{-kBig, -kBig, -kBig}, {kBig, kBig, kBig}};
      above.lo[k] = c[k] - r + h;
      EXPECT_NEAR(volume(c, r, below), want, 1e-15 * sphere_volume(r)) << k << " " << h;
      EXPECT_NEAR(volume(c, r, above), want, 1e-15 * sphere_volume(r)) << k << " " << h;
    }
  }
}

TEST(SphereBox, SlabIsIntegralOfDiscs) {
  const std::array<double, 3> c{0, 0, 0};
  const double r = 1.0;
  const double x0 = -0.3, x1 = 0.55;
  const double want = kPi * (r * r * (x1 - x0) - (x1 * x1 * x1 - x0 * x0 * x0) / 3);
  EXPECT_NEAR(volume(c, r, {{x0, -9, -9}, {x1, 9, 9}}), want, 1e-15);
  EXPECT_NEAR(volume(c, r, {{-9, x0, -9}, {9, x1, 9}}), want, 1e-15);
  EXPECT_NEAR(volume(c, r, {{-9, -9, x0}, {9, 9, x1}}), want, 1e-15);
}

// ---------------------------------------------------------------------------
// sphere_box_volume: general case
// ---------------------------------------------------------------------------

TEST(SphereBox, TwoFacesThroughCentreIsQuarter) {
  const std::array<double, 3> c{0.3, 0.6, -0.2};
  const double r = 0.45;
  const double want = sphere_volume(r) / 4;
  for (int k = 0; k < 3; ++k) {  // k: the uncut axis; i, j: the cut ones
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    for (int side_i = 0; side_i < 2; ++side_i)
      for (int side_j = 0; side_j < 2; ++side_j) {
        Box b{{-kBig, -kBig, -kBig}, {kBig, kBig, kBig}};
        (side_i ? b.lo : b.hi)[i] = c[i];
        (side_j ? b.lo : b.hi)[j] = c[j];
        EXPECT_NEAR(volume(c, r, b), want, 1e-15 * sphere_volume(r)) << k << side_i << side_j;
      }
  }
}

TEST(SphereBox, ThreeFacesThroughCentreIsEighth) {
  const std::array<double, 3> c{0.3, 0.6, -0.2};
  const double r = 0.45;
  for (int o = 0; o < 8; ++o)
    EXPECT_NEAR(volume(c, r, octant_box(c, o)), sphere_volume(r) / 8, 1e-15 * sphere_volume(r)) << o;
}

// Planes x = xc + a and y = yc: by the symmetry y -> -y the part with x > xc + a
// and y > yc is half the cap of height r - a.
TEST(SphereBox, TwoPerpendicularFacesIsHalfCap) {
  const std::array<double, 3> c{-0.4, 0.25, 0.1};
  const double r = 1.3;
  const std::array<std::array<int, 3>, 6> perms = {
      {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (double f : {-0.999, -0.6, -0.2, 0.0, 0.1, 0.5, 0.9, 0.999999}) {
    const double a = f * r;
    const double want = 0.5 * cap(r, r - a);
    for (const auto& p : perms) {
      // axis p[0] has the face at offset a, axis p[1] the face through the centre
      Box b{{-kBig, -kBig, -kBig}, {kBig, kBig, kBig}};
      b.lo[p[0]] = c[p[0]] + a;
      b.lo[p[1]] = c[p[1]];
      EXPECT_NEAR(volume(c, r, b), want, 1e-15 * sphere_volume(r)) << a;
      Box m{{-kBig, -kBig, -kBig}, {kBig, kBig, kBig}};  // mirrored
      m.hi[p[0]] = c[p[0]] - a;
      m.hi[p[1]] = c[p[1]];
      EXPECT_NEAR(volume(c, r, m), want, 1e-15 * sphere_volume(r)) << a;
    }
  }
}

// The eight boxes cut by three planes through any point p tile space, so their
// volumes must sum to the sphere's.
TEST(SphereBox, EightOctantsSumToSphere) {
  std::mt19937_64 rng(1);
  const std::array<double, 3> c{0.1, 0.2, 0.3};
  const double r = 0.5;
  std::uniform_real_distribution<double> u(-1.05 * r, 1.05 * r);
  double worst = 0;
  for (int i = 0; i < 3000; ++i) {
    std::array<double, 3> p{c[0] + u(rng), c[1] + u(rng), c[2] + u(rng)};
    double sum = 0;
    for (int o = 0; o < 8; ++o) sum += volume(c, r, octant_box(p, o));
    worst = std::max(worst, std::fabs(sum - sphere_volume(r)) / sphere_volume(r));
  }
  RecordProperty("octant_sum_max_relative_error", sci(worst));
  std::printf("octant sum: max |sum - V| / V = %.3g\n", worst);
  EXPECT_LT(worst, 1e-14);
}

TEST(SphereBox, ThreeFacesOffCentreMatchReference) {
  std::mt19937_64 rng(2);
  const std::array<double, 3> c{0, 0, 0};
  const double r = 1.0;
  std::uniform_real_distribution<double> u(-r, r);
  double worst = 0;
  for (int i = 0; i < 60; ++i) {
    const std::array<double, 3> p{u(rng), u(rng), u(rng)};
    const Box b = octant_box(p, i % 8);
    const double got = volume(c, r, b), want = reference_volume(c, r, b);
    worst = std::max(worst, std::fabs(got - want) / sphere_volume(r));
  }
  RecordProperty("octant_vs_reference_max_error_over_V", sci(worst));
  std::printf("three faces off centre: max |V - V_ref| / V_sphere = %.3g\n", worst);
  EXPECT_LT(worst, 1e-15);
}

TEST(SphereBox, RandomBoxesMatchReference) {
  std::mt19937_64 rng(3);
  const std::array<double, 3> c{0.5, -0.5, 2.0};
  const double r = 0.3;
  std::uniform_real_distribution<double> u(-1.3 * r, 1.3 * r);
  double worst = 0, worst_rel = 0;
  for (int i = 0; i < 150; ++i) {
    Box b;
    for (int k = 0; k < 3; ++k) {
      double x0 = u(rng), x1 = u(rng);
      if (x0 > x1) std::swap(x0, x1);
      b.lo[k] = c[k] + x0;
      b.hi[k] = c[k] + x1;
    }
    const double got = volume(c, r, b), want = reference_volume(c, r, b);
    worst = std::max(worst, std::fabs(got - want) / sphere_volume(r));
    if (want > 1e-3 * sphere_volume(r)) worst_rel = std::max(worst_rel, std::fabs(got - want) / want);
  }
  RecordProperty("random_boxes_max_error_over_V", sci(worst));
  RecordProperty("random_boxes_max_relative_error", sci(worst_rel));
  std::printf("random boxes: max |V - V_ref| / V_sphere = %.3g, max relative (V > 1e-3 V_sphere) = %.3g\n",
              worst, worst_rel);
  EXPECT_LT(worst, 1e-15);
  EXPECT_LT(worst_rel, 1e-13);
}

// Faces tangent to the sphere, edges grazing it, corners next to the centre:
// breakpoints of A(z) that nearly coincide.
TEST(SphereBox, NearDegenerateConfigurationsMatchReference) {
  const std::array<double, 3> c{0, 0, 0};
  const double r = 1.0;
  std::vector<std::array<double, 3>> corners;
  for (double e : {1e-12, 1e-9, 1e-6, 1e-3, 0.03}) {
    corners.push_back({e, e, e});                            // corner next to the centre
    corners.push_back({e, 0.5, -0.3});                       // face next to the centre
    corners.push_back({1 - e, 0.0, 0.0});                    // face nearly tangent
    const double g = std::sqrt(0.5) * (1 - e);               // edge grazing the surface
    corners.push_back({g, g, 0.1});
    corners.push_back({g, g, -0.999});
    const double t = std::sqrt(1.0 / 3.0) * (1 - e);         // corner near the surface
    corners.push_back({t, t, t});
    corners.push_back({0.6, std::sqrt(1 - 0.36) - e, 0.2});  // corner near an edge's exit
    corners.push_back({0.6, 0.8 * (1 - e), 0.8 * (1 - e)});
  }
  double worst = 0;
  for (const auto& p : corners)
    for (int o = 0; o < 8; ++o) {
      const Box b = octant_box(p, o);
      const double got = volume(c, r, b), want = reference_volume(c, r, b);
      EXPECT_NEAR(got, want, 1e-15 * sphere_volume(r)) << p[0] << " " << p[1] << " " << p[2] << " " << o;
      worst = std::max(worst, std::fabs(got - want) / sphere_volume(r));
    }
  RecordProperty("near_degenerate_max_error_over_V", sci(worst));
  std::printf("near-degenerate: max |V - V_ref| / V_sphere = %.3g\n", worst);
}

// Boxes nearly symmetric about the grain (e.g. the window around the intruder
// itself, whose faces are c -+ h up to rounding) have pairs of nearly equal
// breakpoints.
TEST(SphereBox, NearlySymmetricBoxesMatchReference) {
  const double r = 1.0;
  double worst = 0;
  for (double e : {0.0, 1e-16, 1e-13, 1e-10, 1e-7, 1e-4, 1e-2})
    for (const auto& h : {std::array<double, 3>{0.5, 0.6, 0.7}, std::array<double, 3>{0.7, 0.7, 2.0},
                          std::array<double, 3>{0.3, 0.9, 0.55}}) {
      const std::array<double, 3> c{0.1234567, -0.7654321, 0.3333333};
      Box b;
      for (int k = 0; k < 3; ++k) {
        b.lo[k] = c[k] - h[k] * (1 - e);
        b.hi[k] = c[k] + h[k];
      }
      const double got = volume(c, r, b), want = reference_volume(c, r, b);
      EXPECT_NEAR(got, want, 1e-15 * sphere_volume(r)) << e << " " << h[0];
      worst = std::max(worst, std::fabs(got - want) / sphere_volume(r));
    }
  RecordProperty("nearly_symmetric_max_error_over_V", sci(worst));
}

// Spheres on a cubic lattice of spacing s (overlapping, s < 2r): a box that
// spans whole periods holds n_x n_y n_z sphere volumes, wherever it sits.
TEST(SphereBox, PeriodicLatticeFillsWindowExactly) {
  const double r = 1.0, s = 1.3;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, s);
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const int n[3] = {2 + trial % 3, 3, 2 + trial % 2};
    Box b;
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = u(rng);
      b.hi[k] = b.lo[k] + n[k] * s;
    }
    double sum = 0;
    for (int i = -2; i <= n[0] + 3; ++i)
      for (int j = -2; j <= n[1] + 3; ++j)
        for (int k = -2; k <= n[2] + 3; ++k) sum += volume({i * s, j * s, k * s}, r, b);
    const double want = n[0] * n[1] * n[2] * sphere_volume(r);
    worst = std::max(worst, std::fabs(sum - want) / want);
  }
  RecordProperty("lattice_max_relative_error", sci(worst));
  std::printf("lattice: max relative error of the window's solid volume = %.3g\n", worst);
  EXPECT_LT(worst, 1e-14);
}

// Permuting the axes of the box leaves its volume unchanged. (The slicing axis
// is the one with the fewest pieces, ties going to the lowest index, so tied
// boxes are sliced along different axes in different orientations.)
TEST(SphereBox, AxisPermutationInvariance) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  const std::array<std::array<int, 3>, 6> perms = {
      {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  const std::array<double, 3> c{0, 0, 0};
  double worst = 0;
  for (int i = 0; i < 500; ++i) {
    Box b;
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = u(rng);
      b.hi[k] = b.lo[k] + std::fabs(u(rng));
    }
    const double v0 = volume(c, 1.0, b);
    for (const auto& p : perms) {
      const double v = volume(c, 1.0, {permute(b.lo, p), permute(b.hi, p)});
      worst = std::max(worst, std::fabs(v - v0) / sphere_volume(1.0));
    }
  }
  EXPECT_LT(worst, 1e-15);
}

TEST(SphereBox, SplittingABoxIsAdditive) {
  std::mt19937_64 rng(5);
  const std::array<double, 3> c{-1.0, 0.5, 0.25};
  const double r = 0.8;
  std::uniform_real_distribution<double> u(-1.2 * r, 1.2 * r);
  std::uniform_real_distribution<double> f(0, 1);
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    Box b;
    for (int k = 0; k < 3; ++k) {
      double x0 = u(rng), x1 = u(rng);
      if (x0 > x1) std::swap(x0, x1);
      b.lo[k] = c[k] + x0;
      b.hi[k] = c[k] + x1;
    }
    const double whole = volume(c, r, b);
    if (whole < 1e-3 * sphere_volume(r)) continue;
    const int k = i % 3;
    const double cut = b.lo[k] + f(rng) * (b.hi[k] - b.lo[k]);
    Box left = b, right = b;
    left.hi[k] = cut;
    right.lo[k] = cut;
    worst = std::max(worst, std::fabs(volume(c, r, left) + volume(c, r, right) - whole) / whole);
  }
  RecordProperty("split_max_relative_error", sci(worst));
  EXPECT_LT(worst, 1e-13);
}

// A window tiled by a grid of cells: the cells' volumes sum to the window's.
TEST(SphereBox, GridOfCellsSumsToWhole) {
  const std::array<double, 3> c{0.013, -0.021, 0.007};
  const double r = 0.05;
  const Box window{{-0.04, -0.06, -0.03}, {0.06, 0.02, 0.035}};
  const int n = 7;
  double sum = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const int idx[3] = {i, j, k};
        Box cell;
        for (int d = 0; d < 3; ++d) {
          const double w = (window.hi[d] - window.lo[d]) / n;
          cell.lo[d] = window.lo[d] + idx[d] * w;
          cell.hi[d] = idx[d] == n - 1 ? window.hi[d] : window.lo[d] + (idx[d] + 1) * w;
        }
        sum += volume(c, r, cell);
      }
  const double whole = volume(c, r, window);
  EXPECT_NEAR(sum, whole, 1e-13 * whole);
  EXPECT_NEAR(whole, reference_volume(c, r, window), 1e-15 * sphere_volume(r));
}

TEST(SphereBox, ScalesAsLengthCubed) {
  const std::array<double, 3> c{0.1, 0.2, 0.3};
  const Box b{{0.0, 0.05, 0.45}, {0.35, 0.7, 1.0}};
  const double v = volume(c, 0.4, b);
  const double s = 1e-3;  // e.g. m -> mm grains
  const Box bs{{0.0, 0.05 * s, 0.45 * s}, {0.35 * s, 0.7 * s, 1.0 * s}};
  EXPECT_NEAR(volume({0.1 * s, 0.2 * s, 0.3 * s}, 0.4 * s, bs), v * s * s * s, 1e-14 * v * s * s * s);
}

// ---------------------------------------------------------------------------
// Froude number, free surface
// ---------------------------------------------------------------------------

TEST(Froude, Value) {
  EXPECT_DOUBLE_EQ(grain_froude_number(0.5, 9.81, 0.1), 0.5 / std::sqrt(0.981));
  EXPECT_DOUBLE_EQ(grain_froude_number(0.0, 9.81, 0.1), 0.0);
  EXPECT_DOUBLE_EQ(grain_froude_number(2.0, 4.0, 1.0), 1.0);
}

TEST(Froude, RejectsNonPositiveGravityOrDepth) {
  auto message = [](double v, double g, double h) {
    try {
      grain_froude_number(v, g, h);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message(1, 0, 0.1).find("gravity"), std::string::npos);
  EXPECT_NE(message(1, -9.81, 0.1).find("-9.81"), std::string::npos);
  EXPECT_NE(message(1, 9.81, 0).find("depth"), std::string::npos);
  EXPECT_NE(message(1, 9.81, -0.02).find("-0.02"), std::string::npos);
  EXPECT_NE(message(1, 9.81, std::nan("")).find("nan"), std::string::npos);
  EXPECT_THROW(grain_froude_number(1, std::nan(""), 0.1), std::invalid_argument);
}

TEST(FreeSurface, QuantileOfHandMadeColumn) {
  // tops 1..11 in scrambled order: p = q (n - 1) = 10 q
  const std::vector<double> z = {7, 3, 11, 1, 9, 5, 2, 10, 4, 8, 6};
  EXPECT_DOUBLE_EQ(free_surface_height(z, 1.0), 11.0);
  EXPECT_DOUBLE_EQ(free_surface_height(z, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(free_surface_height(z, 0.5), 6.0);
  EXPECT_DOUBLE_EQ(free_surface_height(z, 0.95), 10.5);
  EXPECT_DOUBLE_EQ(free_surface_height(z, 0.93), 10.3);
  EXPECT_DOUBLE_EQ(free_surface_height({0.42}, 0.95), 0.42);
}

TEST(FreeSurface, IgnoresAFewGrainsThrownUp) {
  // a flat surface at 0.100 m (+-1 mm) and two grains in flight
  std::vector<double> z;
  for (int i = 0; i < 40; ++i) z.push_back(0.099 + 0.002 * (i % 5) / 4.0);
  z.push_back(0.160);
  z.push_back(0.210);
  const double h = free_surface_height(z, 0.95);
  EXPECT_GE(h, 0.099);
  EXPECT_LE(h, 0.101);
  EXPECT_DOUBLE_EQ(free_surface_height(z, 1.0), 0.210);
}

TEST(FreeSurface, RejectsEmptyColumnOrBadQuantile) {
  EXPECT_THROW(free_surface_height({}, 0.95), std::invalid_argument);
  EXPECT_THROW(free_surface_height({1.0}, -0.1), std::invalid_argument);
  EXPECT_THROW(free_surface_height({1.0}, 1.1), std::invalid_argument);
  EXPECT_THROW(free_surface_height({1.0}, std::nan("")), std::invalid_argument);
  EXPECT_THROW(free_surface_height({1.0, std::nan("")}, 0.5), std::invalid_argument);
}
