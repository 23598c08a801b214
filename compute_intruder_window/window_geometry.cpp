// Geometry of the measurement window: see window_geometry.h for the formulas.
#include "window_geometry.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace intruder {

namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------
// 2D: disc of radius rho centred at the origin.
// ---------------------------------------------------------------------------

// sqrt(rho^2 - t^2) for |t| <= rho, without cancellation near |t| = rho.
inline double half_chord(double rho, double t) {
  return std::sqrt(std::max(0.0, (rho - t) * (rho + t)));
}

// What the quadrant areas need of one line x = t or y = t (t clamped to
// [-rho, rho]): the half chord s(t) = sqrt(rho^2 - t^2), the angle
// asin(t/rho) and S(t) = int_0^t s = (t s(t) + rho^2 asin(t/rho)) / 2.
struct Line {
  double t, s, angle, prim;
  Line(double rho, double t_) : t(t_) {
    if (t >= rho) {
      s = 0.0;
      angle = 0.5 * kPi;
    } else if (t <= -rho) {
      s = 0.0;
      angle = -0.5 * kPi;
    } else {
      s = half_chord(rho, t);
      angle = std::atan2(t, s);  // = asin(t/rho), accurate also near |t| = rho
    }
    prim = 0.5 * (t * s + rho * rho * angle);
  }
};

// Area of the disc (origin, radius rho) with x < a and y > c, c = |y| in
// [0, rho]: W(a, c) = S(min(a, x_c)) + S(x_c) - c (min(a, x_c) + x_c), x_c = s(c).
// y carries s(c) and asin(|c|/rho) = |y.angle|.
double area_left_above(double rho, const Line& x, const Line& y) {
  const double c = std::fabs(y.t), xc = y.s;
  if (x.t <= -xc) return 0.0;
  // S(x_c) with asin(x_c/rho) = pi/2 - asin(c/rho)
  const double s_xc = 0.5 * (xc * c + rho * rho * (0.5 * kPi - std::fabs(y.angle)));
  const double s_ac = x.t < xc ? x.prim : s_xc;
  const double ac = std::min(x.t, xc);
  return std::max(0.0, s_ac + s_xc - c * (ac + xc));
}

// Q(a, b) = area of the disc (origin, radius rho) with x < a and y < b.
double area_quadrant(double rho, const Line& x, const Line& y) {
  if (x.t <= -rho || y.t <= -rho) return 0.0;
  const double left = 0.5 * kPi * rho * rho + 2.0 * x.prim;  // C(a) = area {x < a}
  if (y.t >= rho) return left;
  if (y.t >= 0.0) return left - area_left_above(rho, x, y);
  return area_left_above(rho, x, y);  // mirror y -> -y
}

// area(disc at origin, radius rho) n [xlo, xhi] x [ylo, yhi]
double disc_rect_origin(double rho, double xlo, double xhi, double ylo, double yhi) {
  if (!(rho > 0.0)) return 0.0;
  xlo = std::max(xlo, -rho);
  xhi = std::min(xhi, rho);
  ylo = std::max(ylo, -rho);
  yhi = std::min(yhi, rho);
  if (!(xhi > xlo) || !(yhi > ylo)) return 0.0;
  // rectangle inside the disc: exact, and free of the cancellation below
  const double fx = std::max(xlo * xlo, xhi * xhi);
  const double fy = std::max(ylo * ylo, yhi * yhi);
  if (fx + fy <= rho * rho) return (xhi - xlo) * (yhi - ylo);
  const Line x0(rho, xlo), x1(rho, xhi), y0(rho, ylo), y1(rho, yhi);
  const double area = area_quadrant(rho, x1, y1) - area_quadrant(rho, x0, y1) -
                      area_quadrant(rho, x1, y0) + area_quadrant(rho, x0, y0);
  return std::min(std::max(area, 0.0), kPi * rho * rho);
}

// ---------------------------------------------------------------------------
// 3D
// ---------------------------------------------------------------------------

// Cap of height h in [0, 2r] of a sphere of radius r.
inline double cap_volume(double r, double h) { return kPi * h * h * (3.0 * r - h) / 3.0; }

// Volume of the sphere (radius r, centre 0) with x < t, t in [-r, r].
double volume_below(double r, double t) {
  if (t <= 0.0) return cap_volume(r, r + t);
  return 4.0 / 3.0 * kPi * r * r * r - cap_volume(r, r - t);
}

// n-point Gauss-Legendre rule on [-1, 1]: nodes by Newton's method on P_n from
// the Tricomi initial guesses, accurate to a few ulp. Computed once.
template <int N>
struct GaussLegendre {
  double x[N] = {};
  double w[N] = {};
  GaussLegendre() {
    for (int i = 0; i < (N + 1) / 2; ++i) {
      double z = std::cos(kPi * (i + 0.75) / (N + 0.5));
      double dp = 0.0;
      for (int iter = 0; iter < 100; ++iter) {
        double p0 = 1.0, p1 = z;  // P_0, P_1
        for (int k = 2; k <= N; ++k) {
          const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = N * (z * p1 - p0) / (z * z - 1.0);  // P_n'
        const double dz = p1 / dp;
        z -= dz;
        if (std::fabs(dz) < 1e-17) break;
      }
      x[i] = -z;
      x[N - 1 - i] = z;
      w[i] = w[N - 1 - i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
  }
};

// Quadrature parameters of the general case (see sliced_volume()).
constexpr int kOrder = 12;         // Gauss-Legendre points per (sub-)piece
constexpr double kGrading = 1.0;   // sub-piece length <= distance to a singularity / kGrading
constexpr double kResolve = 1e-7;  // singularities closer than this [rad] are not resolved
constexpr double kRootLength = 0.25 * kPi;  // longest sub-piece with the substitution [rad]

// Gauss-Legendre rule on [0, 1], plain and with the substitution x = tau^2
// that makes an analytic function of sqrt(x) smooth in tau:
//   int_0^1 g(x) dx = int_0^1 g(tau^2) 2 tau dtau.
struct PieceRule {
  double x[kOrder] = {}, w[kOrder] = {};            // plain
  double x_sqrt[kOrder] = {}, w_sqrt[kOrder] = {};  // x = tau^2
  PieceRule() {
    const GaussLegendre<kOrder> g;
    for (int i = 0; i < kOrder; ++i) {
      const double tau = 0.5 * (1.0 + g.x[i]);
      x[i] = tau;
      w[i] = 0.5 * g.w[i];
      x_sqrt[i] = tau * tau;
      w_sqrt[i] = g.w[i] * tau;
    }
  }
};

const PieceRule& piece_rule() {
  static const PieceRule rule;  // thread-safe initialisation
  return rule;
}

// dV/dtheta = A(rho) r cos(theta) = A(rho) rho for the slice at height
// u = r sin(theta) of the sphere (radius r, centre 0), rho = r cos(theta), with
// the rectangle [xlo, xhi] x [ylo, yhi] in the slice's coordinates.
struct SliceIntegrand {
  double r, xlo, xhi, ylo, yhi;
  double operator()(double theta) const {
    const double rho = r * std::cos(theta);
    return disc_rect_origin(rho, xlo, xhi, ylo, yhi) * rho;
  }
};

// int_p^q f dtheta; root_p (root_q): f is an analytic function of
// sqrt(theta - p) (of sqrt(q - theta)) rather than of theta. Not both.
double piece_integral(const SliceIntegrand& f, double p, double q, bool root_p, bool root_q) {
  const PieceRule& g = piece_rule();
  const double len = q - p;
  double sum = 0.0;
  if (root_p) {
    for (int i = 0; i < kOrder; ++i) sum += g.w_sqrt[i] * f(p + len * g.x_sqrt[i]);
  } else if (root_q) {
    for (int i = 0; i < kOrder; ++i) sum += g.w_sqrt[i] * f(q - len * g.x_sqrt[i]);
  } else {
    for (int i = 0; i < kOrder; ++i) sum += g.w[i] * f(p + len * g.x[i]);
  }
  return sum * len;
}

// acos(d/r) for 0 <= d < r, from w2 = r^2 - d^2 (accurate near d = r).
inline double polar_angle(double w2, double d) { return std::atan2(std::sqrt(w2), d); }

struct Breakpoint {
  double theta;
  bool root;  // a line breakpoint: square-root behaviour (on the side with the segment)
  bool operator<(const Breakpoint& o) const { return theta < o.theta; }
};

// Volume of the sphere (radius r, centre 0) in the box [a, b] (relative,
// clipped to [-r, r]) from slices normal to axis k, parametrised by the polar
// angle theta = asin(u/r) of the slice height u:
//   V = int_{theta0}^{theta1} A(rho) rho dtheta,  rho = r cos(theta).
//
// Smoothness. A(rho) is analytic for rho > 0 except at
// rho = d, d the distance from the axis to a line of the rectangle (A goes
// like an analytic function of sqrt(rho - d), a segment appearing) or to a
// corner (a kink, analytic on either side). As rho = r cos(theta) is analytic,
// the breakpoints are theta = +-acos(d/r), with the square-root behaviour in
// theta at line breakpoints. The analytic continuation of the formula valid
// on a piece between breakpoints is singular only at line breakpoints (square
// roots) and at the poles theta = +-pi/2 (asin(d/rho) at rho = 0). Slicing by
// theta rather than u keeps these apart: a line at distance d << r from the
// axis has its breakpoint d/r from the pole, in u only d^2/2r.
//
// Quadrature. [theta0, theta1] is split at the breakpoints. Each piece is
// cut into sub-pieces no longer than their distance to the nearest
// singularity outside them (kGrading = 1: sub-pieces graded geometrically
// toward a singularity just outside a piece, e.g. when two breakpoints nearly
// coincide), and a sub-piece touching a line breakpoint gets the substitution
// of piece_integral() and is at most kRootLength long. On a plain sub-piece
// the integrand is analytic inside the ellipse with foci at its ends and
// parameter 3 + sqrt(8), so the 12-point Gauss rule errs by O((3 + sqrt 8)^-24)
// = O(4e-19) of the integrand's size there; the tests measure <= 5e-16 V
// overall (round-off) against an independent long-double integration. Breakpoints
// (and singularities) closer than kResolve are not resolved; the error that
// leaves is of order (kResolve)^(5/2) V, below 1e-17 V.
double sliced_volume(double r, const double a[3], const double b[3], int k) {
  const int i = (k + 1) % 3, j = (k + 2) % 3;
  const SliceIntegrand f{r, a[i], b[i], a[j], b[j]};
  const double half_pi = 0.5 * kPi;
  const double t0 = a[k] <= -r ? -half_pi : std::atan2(a[k], std::sqrt((r - a[k]) * (r + a[k])));
  const double t1 = b[k] >= r ? half_pi : std::atan2(b[k], std::sqrt((r - b[k]) * (r + b[k])));

  Breakpoint brk[2 + 16];
  double sing[2 + 8];
  int nb = 0, ns = 0;
  brk[nb++] = {t0, false};
  brk[nb++] = {t1, false};
  sing[ns++] = -half_pi;
  sing[ns++] = half_pi;
  auto add = [&](double w2, double d, bool line) {
    const double t = polar_angle(w2, d);
    if (t > t0 && t < t1) brk[nb++] = {t, line};
    if (-t > t0 && -t < t1) brk[nb++] = {-t, line};
    if (line) {
      sing[ns++] = t;
      sing[ns++] = -t;
      // just outside the range: give its end the square-root treatment
      for (double e : {t, -t}) {
        if (std::fabs(e - t0) < kResolve) brk[0].root = true;
        if (std::fabs(e - t1) < kResolve) brk[1].root = true;
      }
    }
  };
  const double xs[2] = {a[i], b[i]}, ys[2] = {a[j], b[j]};
  for (int n = 0; n < 2; ++n) {
    for (double t : {xs[n], ys[n]}) {
      const double d = std::fabs(t);
      if (d < r) add((r - d) * (r + d), d, true);
    }
    for (int m = 0; m < 2; ++m) {
      const double d2 = xs[n] * xs[n] + ys[m] * ys[m];
      if (d2 < r * r) add(r * r - d2, std::sqrt(d2), false);
    }
  }
  std::sort(brk, brk + nb);
  // Merge breakpoints closer than kResolve (keeping the range ends): the part
  // of A between them is not resolved, an error of order kResolve^(5/2) r^3.
  int kept = 0;
  for (int n = 1; n < nb; ++n) {
    if (brk[n].theta - brk[kept].theta >= kResolve || (n == nb - 1 && kept == 0)) {
      brk[++kept] = brk[n];
    } else {
      brk[kept].root = brk[kept].root || brk[n].root;
      if (n == nb - 1) brk[kept].theta = brk[n].theta;
    }
  }
  nb = kept + 1;

  const double inf = std::numeric_limits<double>::infinity();
  double volume = 0.0;
  for (int n = 0; n + 1 < nb; ++n) {
    const double p = brk[n].theta, q = brk[n + 1].theta;
    if (!(q > p)) continue;
    // nearest singularities outside [p - kResolve, q + kResolve]
    double s_lo = -inf, s_hi = inf;
    for (int m = 0; m < ns; ++m) {
      if (sing[m] < p - kResolve) s_lo = std::max(s_lo, sing[m]);
      if (sing[m] > q + kResolve) s_hi = std::min(s_hi, sing[m]);
    }
    // Sub-pieces [x, y], each no longer than 1/kGrading times its distance to
    // the nearest singularity outside it: s_lo, s_hi, and the piece's own
    // line-breakpoint ends for the sub-pieces that do not touch them (a
    // sub-piece touching one gets the substitution, never both at once).
    const bool root_p = brk[n].root, root_q = brk[n + 1].root;
    for (double x = p; x < q;) {
      const double left = (x == p || !root_p) ? s_lo : p;
      double y_left = x + (x - left) / kGrading;
      if (x == p && root_p) y_left = std::min(y_left, p + kRootLength);
      const bool reach_q = q <= y_left && q - x <= (s_hi - q) / kGrading &&
                           !(x == p && root_p && root_q) && (!root_q || q - x <= kRootLength);
      const double right = root_q ? q : s_hi;
      double y = reach_q ? q : std::min({q, y_left, (right + kGrading * x) / (kGrading + 1.0)});
      if (!(y > x)) y = q;  // a piece a few ulp long, where the rule does not matter
      const bool sub_root_p = x == p && root_p;
      volume += piece_integral(f, x, y, sub_root_p, y == q && root_q && !sub_root_p);
      x = y;
    }
  }
  return volume;
}

// Number of breakpoints strictly inside the box's range along axis k (the
// pieces sliced_volume(..., k) integrates, less one), from squared distances.
int count_breakpoints(double r, const double a[3], const double b[3], int k) {
  const int i = (k + 1) % 3, j = (k + 2) % 3;
  const double xs[2] = {a[i], b[i]}, ys[2] = {a[j], b[j]};
  int count = 0;
  auto add = [&](double d2) {
    if (!(d2 < r * r)) return;
    const double w2 = r * r - d2;  // u^2 of the breakpoints u = +-sqrt(w2)
    if (b[k] > 0.0 && w2 < b[k] * b[k] && (a[k] < 0.0 || w2 > a[k] * a[k])) ++count;
    if (a[k] < 0.0 && w2 < a[k] * a[k] && (b[k] > 0.0 || w2 > b[k] * b[k])) ++count;
  };
  for (int n = 0; n < 2; ++n) {
    add(xs[n] * xs[n]);
    add(ys[n] * ys[n]);
    for (int m = 0; m < 2; ++m) add(xs[n] * xs[n] + ys[m] * ys[m]);
  }
  return count;
}

}  // namespace

double disc_rectangle_area(double cx, double cy, double rho, double xlo, double xhi, double ylo,
                           double yhi) {
  return disc_rect_origin(rho, xlo - cx, xhi - cx, ylo - cy, yhi - cy);
}

double sphere_box_volume(const double centre[3], double radius, const double lo[3],
                         const double hi[3]) {
  const double r = radius;
  if (!(r > 0.0)) return 0.0;
  const double v_sphere = 4.0 / 3.0 * kPi * r * r * r;

  // box relative to the centre
  double a[3], b[3];
  double gap2 = 0.0;     // squared distance from the centre to the box
  double corner2 = 0.0;  // squared distance to the farthest box corner
  for (int k = 0; k < 3; ++k) {
    a[k] = lo[k] - centre[k];
    b[k] = hi[k] - centre[k];
    if (!(b[k] > a[k])) return 0.0;  // empty, degenerate or NaN
    if (a[k] > 0.0) gap2 += a[k] * a[k];
    else if (b[k] < 0.0) gap2 += b[k] * b[k];
    corner2 += std::max(a[k] * a[k], b[k] * b[k]);
  }
  if (gap2 >= r * r) return 0.0;
  if (corner2 <= r * r) return (b[0] - a[0]) * (b[1] - a[1]) * (b[2] - a[2]);

  // clip to the sphere's bounding cube; count the axes whose faces cut it
  int n_cut = 0, cut_axis = -1;
  for (int k = 0; k < 3; ++k) {
    a[k] = std::max(a[k], -r);
    b[k] = std::min(b[k], r);
    if (a[k] > -r || b[k] < r) {
      ++n_cut;
      cut_axis = k;
    }
  }
  if (n_cut == 0) return v_sphere;
  if (n_cut == 1) {
    const double v = volume_below(r, b[cut_axis]) - volume_below(r, a[cut_axis]);
    return std::min(std::max(v, 0.0), v_sphere);
  }

  // general case: slice along the axis that gives the fewest pieces
  int axis = 0, fewest = count_breakpoints(r, a, b, 0);
  for (int k = 1; k < 3; ++k) {
    const int n = count_breakpoints(r, a, b, k);
    if (n < fewest) {
      fewest = n;
      axis = k;
    }
  }
  return std::min(std::max(sliced_volume(r, a, b, axis), 0.0), v_sphere);
}

double grain_froude_number(double speed, double gravity, double depth) {
  if (!(gravity > 0.0)) {
    std::ostringstream msg;
    msg << "grain_froude_number: gravity must be > 0, got " << gravity;
    throw std::invalid_argument(msg.str());
  }
  if (!(depth > 0.0)) {
    std::ostringstream msg;
    msg << "grain_froude_number: depth below the free surface must be > 0, got " << depth;
    throw std::invalid_argument(msg.str());
  }
  return speed / std::sqrt(gravity * depth);
}

double free_surface_height(const std::vector<double>& z_top, double quantile) {
  if (z_top.empty()) throw std::invalid_argument("free_surface_height: no grains in the column");
  if (!(quantile >= 0.0 && quantile <= 1.0)) {
    std::ostringstream msg;
    msg << "free_surface_height: quantile must be in [0, 1], got " << quantile;
    throw std::invalid_argument(msg.str());
  }
  for (double v : z_top)
    if (!std::isfinite(v)) throw std::invalid_argument("free_surface_height: non-finite z_top");
  std::vector<double> z(z_top);
  const double p = quantile * static_cast<double>(z.size() - 1);
  const double k = std::floor(p);
  const auto kth = z.begin() + static_cast<std::ptrdiff_t>(k);
  std::nth_element(z.begin(), kth, z.end());  // *kth = z_(k), larger ones after it
  const double frac = p - k;
  if (frac == 0.0) return *kth;  // includes q = 1 (k = n - 1)
  const double next = *std::min_element(kth + 1, z.end());  // z_(k+1)
  return *kth + frac * (next - *kth);
}

}  // namespace intruder
