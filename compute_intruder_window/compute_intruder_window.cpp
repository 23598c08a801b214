/* ----------------------------------------------------------------------
   compute intruder/window

   The window is centred on the intruder in x and y, w delta wide in both,
   and reaches from the base of the box to `above` delta over the intruder's
   centroid. Its solid volume is the exact volume of every grain's sphere
   inside it (window_geometry.h), so grains cut by its faces count in part.
   Periodic dimensions use the minimum image relative to the window centre;
   the box must then be at least w delta + one grain wider than the window.

   Free surface: the window's footprint is cut into delta x delta cells over
   the whole height of the bed; the surface is the median over the cells of
   the highest grain top (z + r) in each. A few grains thrown up move only
   their own cells, which the median ignores.

   Vertical stress at the intruder's depth (with stress yes: it needs every
   contact's force, which the pair style then stores every step, at a cost of
   ~80 % of a step; meant for checking a settled bed): the z components of the contact
   forces that cross the horizontal plane through the intruder's centroid
   (force on the upper grain by the lower one; a centre on the plane counts
   as above it), summed over the whole box and divided by its horizontal
   area. In a static bed without side walls it
   equals the weight of the grains above per unit area.
------------------------------------------------------------------------- */

#include "compute_intruder_window.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix_contact_property_atom.h"
#include "fix_gravity.h"
#include "force.h"
#include "group.h"
#include "modify.h"
#include "pair_gran.h"
#include "update.h"

#include "contact_store.h"
#include "parse.h"
#include "window_geometry.h"

using namespace LAMMPS_NS;
using intruder::quoted;


ComputeIntruderWindow::ComputeIntruderWindow(LAMMPS *lmp, int &iarg, int narg, char **arg)
    : Compute(lmp, iarg, narg, arg), intruder_group_(-1), axis_(0), delta_(0.0), width_(6.0),
      above_(3.0), gravity_(0.0), stress_(false), pair_(nullptr), contact_forces_(nullptr) {
  const std::string usage =
      "Compute intruder/window: usage: compute ID group-ID intruder/window intruder GROUP "
      "[delta D] [width W] [above A] [axis x|y|z] [stress no|yes]";
  auto fail = [&](const std::string &why) { error->all(FLERR, why.c_str()); };
  intruder::Keywords kw("Compute intruder/window", usage,
                        {{"intruder", 1, nullptr}, {"delta", 1, nullptr}, {"width", 1, nullptr},
                         {"above", 1, nullptr}, {"axis", 1, nullptr}, {"stress", 1, nullptr}});
  try {
    kw.parse(narg, arg, iarg);
    iarg = narg;
    const char *name = kw.value("intruder");
    intruder_group_ = group->find(name);
    if (intruder_group_ < 0) kw.fail(std::string("no group ") + quoted(name));
    if (kw.has("delta")) delta_ = kw.positive("delta");
    if (kw.has("width")) width_ = kw.positive("width");
    if (width_ < 1.0)
      kw.bad_value("width", "at least 1 (in units of delta: the free surface is measured in delta x "
                   "delta columns, and the window must hold one)");
    if (kw.has("above")) above_ = kw.positive("above");
    if (kw.has("stress")) stress_ = kw.yes_no("stress");
    if (kw.has("axis")) axis_ = kw.axis("axis");
  } catch (const intruder::ParseError &e) {
    fail(e.what());
  }
  if (group->count(intruder_group_) != 1)
    fail(std::string("Compute intruder/window: the intruder group ") +
         quoted(group->names[intruder_group_]) + " must hold exactly one atom");
  if (!atom->radius_flag) fail("Compute intruder/window requires per-atom radii (granular atom style)");
  if (domain->dimension != 3) fail("Compute intruder/window requires a 3d simulation");

  if (stress_) {  // every contact's force, every step: costly, meant for a static bed
    pair_ = dynamic_cast<PairGran *>(force->pair_match("gran", 0));
    if (!pair_) fail("Compute intruder/window stress yes requires pair_style gran defined before it");
    pair_->do_store_contact_forces();
  }

  vector_flag = 1;
  size_vector = kSizeVector;
  extvector = 0;
  vector = new double[kSizeVector];
  for (int i = 0; i < kSizeVector; i++) vector[i] = 0.0;
}

ComputeIntruderWindow::~ComputeIntruderWindow() { delete[] vector; }

void ComputeIntruderWindow::init() {
  if (stress_) {
    contact_forces_ = pair_->fix_contact_forces();
    if (!contact_forces_)
      error->all(FLERR, "Compute intruder/window: pair gran does not store contact forces");
  }
  int n = 0;
  gravity_ = 0.0;
  for (int i = 0; i < modify->nfix; i++) {
    if (strcmp(modify->fix[i]->style, "gravity") != 0) continue;
    double g[3];
    static_cast<FixGravity *>(modify->fix[i])->get_gravity(g);
    gravity_ = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    n++;
  }
  if (n != 1) error->all(FLERR, "Compute intruder/window needs exactly one fix gravity (for Fr)");
}

void ComputeIntruderWindow::compute_vector() {
  invoked_vector = update->ntimestep;
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **v = atom->v;
  double *radius = atom->radius;
  int *mask = atom->mask;
  const int ibit = group->bitmask[intruder_group_];

  // the intruder: position, velocity, diameter (from its owner)
  double mine[5] = {0, 0, 0, 0, 0}, intr[5];
  for (int i = 0; i < nlocal; i++)
    if (mask[i] & ibit) {
      mine[0] = x[i][0];
      mine[1] = x[i][1];
      mine[2] = x[i][2];
      mine[3] = v[i][axis_];
      mine[4] = 2.0 * radius[i];
    }
  MPI_Allreduce(mine, intr, 5, MPI_DOUBLE, MPI_SUM, world);
  const double delta = delta_ > 0.0 ? delta_ : intr[4];
  const double half = 0.5 * width_ * delta;
  if (2.0 * half < intr[4]) {
    char msg[256];
    snprintf(msg, sizeof msg,
             "Compute intruder/window: the window (width %g x delta %g m = %g m) is narrower than the "
             "intruder it is centred on (diameter %g m): give a larger delta or width",
             width_, delta, 2.0 * half, intr[4]);
    error->all(FLERR, msg);
  }
  const double zbase = domain->boxlo[2];
  const double lo[3] = {-half, -half, zbase};
  const double hi[3] = {half, half, intr[2] + above_ * delta};
  const double prd[2] = {domain->xprd, domain->yprd};
  for (int d = 0; d < 2; d++)
    if (domain->periodicity[d] && prd[d] < 2.0 * half + 2.0 * delta)
      error->all(FLERR, "Compute intruder/window: the periodic box is too narrow for the window");
  // a walled (non-periodic) side: the window must lie inside the box, or its volume
  // would count empty space beyond the wall and dilute the solid fraction. A window
  // wider than the box is refused; one that would cross a wall as the intruder drifts
  // (a 6 delta window in the calibration box's 8 delta width) is moved along that side
  // to touch the wall instead, so it keeps its volume inside the box.
  double centre[2] = {intr[0], intr[1]};
  for (int d = 0; d < 2; d++) {
    if (domain->periodicity[d]) continue;
    if (2.0 * half > domain->boxhi[d] - domain->boxlo[d] + 1e-12 * prd[d]) {
      char msg[512];
      snprintf(msg, sizeof msg,
               "Compute intruder/window: the window (width %g delta = %g m, centred on the intruder "
               "at %c = %g m) reaches outside the walled box (%g .. %g m) in %c: its solid fraction "
               "would count empty space; give a smaller width",
               width_, 2.0 * half, "xy"[d], intr[d], domain->boxlo[d], domain->boxhi[d], "xy"[d]);
      error->all(FLERR, msg);
    }
    centre[d] = std::min(std::max(intr[d], domain->boxlo[d] + half), domain->boxhi[d] - half);
  }

  // window volume, grains in it, free-surface cells
  const int ncell = std::max(1, static_cast<int>(std::lround(width_)));
  std::vector<double> cell_top(ncell * ncell, -1e300);
  double local[3] = {0.0, 0.0, 0.0};  // solid volume, grains touching, stress sum
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    double c[3] = {x[i][0] - centre[0], x[i][1] - centre[1], x[i][2]};
    for (int d = 0; d < 2; d++)
      if (domain->periodicity[d]) c[d] -= prd[d] * std::round(c[d] / prd[d]);
    const double r = radius[i];
    if (std::fabs(c[0]) < half && std::fabs(c[1]) < half) {
      const int ix = std::min(ncell - 1, static_cast<int>((c[0] + half) / (2 * half) * ncell));
      const int iy = std::min(ncell - 1, static_cast<int>((c[1] + half) / (2 * half) * ncell));
      double &top = cell_top[iy * ncell + ix];
      top = std::max(top, c[2] + r);
    }
    if (c[0] + r <= lo[0] || c[0] - r >= hi[0] || c[1] + r <= lo[1] || c[1] - r >= hi[1] ||
        c[2] - r >= hi[2])
      continue;
    const double vol = intruder::sphere_box_volume(c, r, lo, hi);
    if (vol > 0.0) {
      local[0] += vol;
      local[1] += 1.0;
    }
  }

  // vertical stress across the plane z = z_intruder: each contact once
  const double zp = intr[2];
  if (stress_) intruder::for_each_contact_once(lmp, contact_forces_, [&](int i, int j, const double *f_on_i) {
    // a centre on the plane (the intruder's own) counts as above it
    const bool i_above = x[i][2] >= zp, j_above = x[j][2] >= zp;
    if (i_above == j_above) return;  // does not cross the plane
    local[2] += i_above ? f_on_i[2] : -f_on_i[2];  // on the upper grain by the lower one
  });

  double global[3];
  MPI_Allreduce(local, global, 3, MPI_DOUBLE, MPI_SUM, world);
  std::vector<double> tops(cell_top.size());
  MPI_Allreduce(cell_top.data(), tops.data(), static_cast<int>(tops.size()), MPI_DOUBLE, MPI_MAX, world);
  std::vector<double> filled;
  for (double t : tops)
    if (t > -1e299) filled.push_back(t);

  const double window_volume = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
  const double surface = filled.empty() ? zbase : intruder::free_surface_height(filled, 0.5);
  const double depth = surface - intr[2];
  vector[0] = global[0] / window_volume;
  vector[1] = depth > 0.0 ? intruder::grain_froude_number(std::fabs(intr[3]), gravity_, depth) : 0.0;
  vector[2] = depth;
  vector[3] = surface;
  vector[4] = intr[3];
  vector[5] = window_volume;
  vector[6] = stress_ ? global[2] / (domain->xprd * domain->yprd) : std::nan("");
  vector[7] = global[1];
  vector[8] = global[0];
}
