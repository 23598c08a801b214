// Geometry of the measurement window that travels with the dragged intruder,
// free of LIGGGHTS types: the exact volume a spherical grain contributes to an
// axis-aligned box (for the solid volume fraction phi = sum_i V_i / V_box),
// the free-surface height of the bed and the intruder's Froude number.
//
// Units are those of the caller (LIGGGHTS "units si": m, m/s, m/s^2); every
// function is homogeneous in length, so any consistent unit system works.
//
// Accuracy of sphere_box_volume() (measured by tests/cpp/test_window_geometry
// against closed forms, the eight-octant sum rule and an independent
// long-double integration in a different slicing direction): the absolute
// error is below 1e-15 * (4/3 pi r^3) in every configuration tested,
// including the near-degenerate ones (faces tangent to the sphere, edges
// and corners within 1e-9 r of the centre or of the surface). Relative to the
// result itself this is 1e-15 for pieces holding a sizeable fraction of the
// grain; it degrades as V_sphere / V for slivers much smaller than the grain,
// which is irrelevant for a volume fraction.
#ifndef INTRUDER_WINDOW_GEOMETRY_H
#define INTRUDER_WINDOW_GEOMETRY_H

#include <vector>

namespace intruder {

// Area of the intersection of the disc of centre (cx, cy) and radius rho with
// the rectangle [xlo, xhi] x [ylo, yhi] [length^2], in closed form.
//
// With the disc moved to the origin, let Q(a, b) be the area of the disc in
// the quadrant {x < a, y < b}. By inclusion-exclusion over the corners,
//   area = Q(xhi, yhi) - Q(xlo, yhi) - Q(xhi, ylo) + Q(xlo, ylo).
// Q follows from two elementary areas, with s(x) = sqrt(rho^2 - x^2):
//   C(a)    = area {x < a}           = rho^2 (pi/2 + asin(a/rho)) + a s(a),
//   W(a, c) = area {x < a, y > c}, c >= 0, x_c = sqrt(rho^2 - c^2):
//           = int_{-x_c}^{min(a, x_c)} (s(x) - c) dx
//           = S(a') + S(x_c) - c (a' + x_c),  a' = min(a, x_c) >= -x_c,
//             S(x) = (x s(x) + rho^2 asin(x/rho)) / 2   (S' = s, S odd),
// and Q(a, b) = C(a) - W(a, b) for b >= 0 (remove the part above y = b), and
// Q(a, b) = W(a, -b) for b < 0 (mirror y -> -y), with a, b clamped to
// [-rho, rho]. The rectangle is clipped to the disc's bounding square first;
// a rectangle inside the disc returns its own area exactly.
//
// Accuracy: absolute error a few ulp of pi rho^2. Empty rectangles
// (xhi <= xlo or yhi <= ylo) and rho <= 0 give 0.
double disc_rectangle_area(double cx, double cy, double rho, double xlo, double xhi, double ylo,
                           double yhi);

// Volume of the intersection of the sphere (centre, radius) with the box
// [lo, hi] [length^3]. Exact to round-off for every box, smaller or larger
// than the sphere; an empty or degenerate box (hi[k] <= lo[k] for some k) or
// radius <= 0 gives 0.
//
// Closed forms (V = 4/3 pi r^3, cap of height h: V_cap(h) = pi h^2 (3r - h)/3):
//   sphere inside the box                 V
//   sphere and box disjoint               0
//   box inside the sphere (all corners)   the box volume
//   box faces cut the sphere along one axis only (one face, or two
//   opposite faces: a slab)               V_below(t_hi) - V_below(t_lo),
//                                         V_below(t) = V_cap(r + t) for t <= 0,
//                                         V - V_cap(r - t) for t > 0,
//                                         t the face offset from the centre.
// General case (faces of two or three axes cut the sphere):
//   V = int_{z0}^{z1} A(z) dz,  A(z) = disc_rectangle_area(xc, yc, rho(z), ...),
//   rho(z) = sqrt(r^2 - (z - zc)^2),  [z0, z1] = [lo_z, hi_z] n [zc - r, zc + r].
// A(z) is smooth except where its closed form switches branch: where rho(z)
// equals the distance d from the sphere centre to an edge line x = const or
// y = const, or to an edge through a box corner, i.e. at z = zc +- sqrt(r^2 - d^2).
// Near such a point A behaves like an analytic function of sqrt(|z - z*|), and
// so it does at the poles z = zc +- r. [z0, z1] is split at all these points;
// each piece [a, b] is mapped by z = m + h sin(t), m = (a+b)/2, h = (b-a)/2,
// t in [-pi/2, pi/2], which turns sqrt(b - z) = sqrt(2h) sin(pi/4 - t/2) and
// sqrt(z - a) into smooth functions of t, and
//   int_a^b A dz = int A(m + h sin t) h cos t dt
// is integrated by 10-point Gauss-Legendre rules, bisecting in t wherever a
// rule and the sum over its two halves differ by more than 1e-16 V (this only
// happens when two breakpoints nearly coincide, e.g. an edge grazing the
// surface). Cost: about 0.2 us in the fast paths, 5-20 us in the general case
// (see the timing test).
double sphere_box_volume(const double centre[3], double radius, const double lo[3],
                         const double hi[3]);

// Froude number of the dragged intruder (Eq. 6 of the paper),
//   Fr = v / sqrt(g h),
// v = speed of the intruder [m/s], g = gravitational acceleration [m/s^2],
// h = depth of the intruder below the free surface [m]. The speed is used as
// given (a negative value gives a negative Fr). Throws std::invalid_argument
// unless g > 0 and h > 0 (an intruder at or above the surface has no Froude
// depth); the message names the offending value.
double grain_froude_number(double speed, double gravity, double depth);

// Height of the free surface of the bed [m] from the tops z_i + r_i of the
// grains in a vertical column around the intruder: the upper quantile q of
// z_top, with linear interpolation between order statistics (the "type 7"
// estimator of Hyndman & Fan 1996, as numpy.quantile and R's default):
//   p = q (n - 1),  k = floor(p),  H = z_(k) + (p - k) (z_(k+1) - z_(k)),
// z_(0) <= ... <= z_(n-1) the sorted tops. q = 1 is the maximum.
//
// Why a quantile: the intruder throws grains up ahead of it and a few are
// always in flight or resting on top of the heap; the maximum follows the
// highest of them and jumps by grain diameters from one evaluation to the
// next, while an upper quantile such as q = 0.95 ignores the top 5 % of the
// column and follows the bulk surface. Choose q so that q n grains lie below
// the surface layer's top, e.g. q = 1 - (surface layer grains)/(2 n).
//
// Throws std::invalid_argument for an empty z_top or q outside [0, 1].
// O(n): the input is copied and partially ordered with std::nth_element.
double free_surface_height(const std::vector<double>& z_top, double quantile);

}  // namespace intruder

#endif
