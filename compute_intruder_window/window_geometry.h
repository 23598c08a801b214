// Geometry of the measurement window that travels with the dragged intruder,
// free of LIGGGHTS types: the exact volume a spherical grain contributes to an
// axis-aligned box (for the solid volume fraction phi = sum_i V_i / V_box),
// the free-surface height of the bed and the intruder's Froude number.
//
// Units are those of the caller (LIGGGHTS "units si": m, m/s, m/s^2); the
// geometry is homogeneous in length, so any consistent unit system works.
#ifndef INTRUDER_WINDOW_GEOMETRY_H
#define INTRUDER_WINDOW_GEOMETRY_H

#include <vector>

namespace intruder {

// Area [length^2] of the intersection of the disc of centre (cx, cy) and
// radius rho with the rectangle [xlo, xhi] x [ylo, yhi], in closed form.
//
// With the disc moved to the origin, let Q(a, b) be the area of the disc in
// the quadrant {x < a, y < b}. By inclusion-exclusion over the corners,
//   area = Q(xhi, yhi) - Q(xlo, yhi) - Q(xhi, ylo) + Q(xlo, ylo).
// Q follows from two elementary areas. With s(x) = sqrt(rho^2 - x^2) and its
// primitive S(x) = int_0^x s = (x s(x) + rho^2 asin(x/rho)) / 2 (S odd):
//   C(a)    = area {x < a}                 = pi rho^2 / 2 + 2 S(a),
//   W(a, c) = area {x < a, y > c}, c >= 0  = int_{-x_c}^{a'} (s(x) - c) dx
//           = S(a') + S(x_c) - c (a' + x_c),  x_c = s(c),  a' = min(a, x_c),
//             (0 if a <= -x_c), with S(x_c) = (x_c c + rho^2 acos(c/rho)) / 2;
//   Q(a, b) = C(a) - W(a, b)   for b >= 0 (remove the part above y = b),
//   Q(a, b) = W(a, -b)         for b < 0  (mirror y -> -y),
// a and b clamped to [-rho, rho]. The rectangle is first clipped to the
// disc's bounding square; a rectangle inside the disc returns its own area
// exactly.
//
// Accuracy: absolute error a few ulp of pi rho^2 (measured <= 3e-16 pi rho^2
// against an independent chord integration). Empty rectangles (xhi <= xlo or
// yhi <= ylo) and rho <= 0 give 0.
double disc_rectangle_area(double cx, double cy, double rho, double xlo, double xhi, double ylo,
                           double yhi);

// Volume [length^3] of the intersection of the sphere (centre, radius) with
// the box [lo, hi]: any box, larger or smaller than the sphere. An empty or
// degenerate box (hi[k] <= lo[k] for some k), radius <= 0 or NaN input give 0.
//
// Closed forms, with V = 4/3 pi r^3 and the cap of height h
// V_cap(h) = pi h^2 (3r - h) / 3:
//   sphere inside the box                        V
//   sphere and box disjoint                      0
//   box inside the sphere (all eight corners)    the box volume
//   faces of one axis only cut the sphere (one face, or a slab)
//     V_below(t_hi) - V_below(t_lo),  t the faces' offsets from the centre
//     along that axis, V_below(t) = V_cap(r + t) for t <= 0 and
//     V - V_cap(r - t) for t > 0 (always the smaller cap: no cancellation).
// General case (faces of two or three axes cut the sphere):
//   V = int A(u) du over the box's range of u = z - zc (for slices normal to
//   z; the code picks the axis that gives the fewest pieces), A(u) the area
//   disc_rectangle_area() of the slice, a disc of radius
//   rho = sqrt(r^2 - u^2), in the box's rectangle. A changes its closed form
//   where rho equals the distance d from the slicing axis to a line of the
//   rectangle (there A goes like sqrt(rho - d)^3) or to one of its corners (a
//   kink). The integral is taken in the polar angle u = r sin(theta),
//   V = int A(r cos theta) r cos(theta) dtheta, split at the breakpoints
//   theta = +-acos(d/r); on each piece a 12-point Gauss-Legendre rule, with
//   the substitution theta - theta* = (length) tau^2 at line breakpoints
//   (which makes the square-root behaviour smooth), and with the pieces graded
//   geometrically toward any singularity of the integrand's analytic
//   continuation lying just outside them (nearly coincident breakpoints).
//   No adaptivity and no tolerance: the same work for the same geometry.
//
// Accuracy, measured by tests/cpp/test_window_geometry.cpp against closed
// forms, the eight-octant sum rule, a periodic lattice and an independent
// long-double integration along another axis: absolute error <= 5e-16 V in
// all configurations tested, near-degenerate ones included (faces tangent to
// the sphere, edges and corners within 1e-12 r of the centre or of the
// surface, faces symmetric about the centre to 1e-16); relative to the
// result, <= 4e-15 for results above 1e-3 V. The error is absolute, so the
// relative error of slivers far smaller than the grain grows as V / result.
//
// Cost (benchmarks/bench_window_geometry.cpp, one core of a shared 2-core VM, -O2):
// ~0.01-0.02 us in the fast paths; ~2-3 us with faces of two axes (a box
// edge through the grain), ~7-10 us with three (a box corner), up to ~15 us
// with nearly coincident breakpoints.
double sphere_box_volume(const double centre[3], double radius, const double lo[3],
                         const double hi[3]);

// Froude number of the dragged intruder (Eq. 6 of the paper):
//   Fr = v / sqrt(g h),
// v = speed of the intruder [m/s], g = gravitational acceleration [m/s^2]
// (its magnitude), h = depth of the intruder below the free surface [m].
// The speed is used as given. Throws std::invalid_argument unless g > 0 and
// h > 0 (an intruder at or above the surface has no Froude depth); the
// message names the offending value.
double grain_froude_number(double speed, double gravity, double depth);

// Height of the free surface of the bed [m], for the Froude depth, from the
// tops z_i + r_i of the grains in a vertical column around the intruder: the
// upper quantile q of z_top, interpolated linearly between order statistics
// (Hyndman & Fan's type 7, the default of numpy.quantile and R):
//   p = q (n - 1),  k = floor(p),  H = z_(k) + (p - k) (z_(k+1) - z_(k)),
// with z_(0) <= ... <= z_(n-1) the sorted tops; q = 1 gives the maximum.
//
// Why a quantile: the intruder throws grains up ahead of it, so a few are
// always in flight or perched on top of the others. The maximum follows the
// highest of them and jumps by grain diameters from one evaluation to the
// next; an upper quantile such as q = 0.95 ignores the top 5 % of the column
// and follows the surface of the bulk.
//
// Throws std::invalid_argument for an empty or non-finite z_top, or q
// outside [0, 1]. O(n): the input is copied and partially ordered.
double free_surface_height(const std::vector<double>& z_top, double quantile);

}  // namespace intruder

#endif
