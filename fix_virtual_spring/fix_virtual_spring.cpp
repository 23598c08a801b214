/* ----------------------------------------------------------------------
   fix virtual/spring

   The group (the grain intruder) is pulled along one axis by a linear spring
   whose far end, the tether, moves at constant velocity V:
       T = K (x_tether - q),   x_tether(t) = x_tether(0) + V t
   applied at the group's centre of mass and shared among its atoms by mass,
   as stock fix spring does. Without a guide q = x_cm and the force acts along
   the axis; with a guide point g (the wire runs from the intruder through g
   to the puller) q = g_axis - |g - r_cm| and the force T acts along (g - r_cm). The spring law and the work integrals live in
   virtual_spring_core.{h,cpp}; this class only moves data in and out.
------------------------------------------------------------------------- */

#include "fix_virtual_spring.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "group.h"
#include "update.h"

#include "parse.h"

using namespace LAMMPS_NS;
using intruder::quoted;
using namespace FixConst;

namespace {

const int kSizeVector = 8;
// Restart record: a version tag, then the fields below in this order.
// Version 2 ended at R_RAMP; version 3 added tmax (0: none); version 4 the tether3d fields.
// Versions 2 and 3 are read (without tether3d).
const double kRestartVersion = 4.0;
enum RestartField {
  R_VERSION, R_AXIS, R_K, R_VELOCITY, R_CABLE,
  R_TETHER, R_ELAPSED, R_WSPRING, R_WPULLER,
  R_GUIDE, R_GX, R_GY, R_GZ, R_RAMP, R_TMAX, R_T3D, R_PX, R_PY, R_PZ, R_SIZE
};
const int kSizeVersion2 = R_TMAX;
const int kSizeVersion3 = R_T3D;
// what a timestep must resolve (check_resolved)
const double kMinStepsPerPeriod = 10.0;
const double kMaxTravelPerStep = 0.1;


}  // namespace

/* ---------------------------------------------------------------------- */

FixVirtualSpring::FixVirtualSpring(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), axis_(0), natoms_(0), xcm_(0.0), vcm_(0.0), mass_(0.0),
      tension_(0.0), tmax_(0.0), tmax_given_(false), tether_given_(false), tether_arg_(0.0), guide_(false),
      tether3d_(false), rotate_(true), q_(0.0), wire_(0.0) {
  for (int d = 0; d < 3; d++) guide_pt_[d] = tether_pt_[d] = rcm_[d] = dir_[d] = 0.0;
  const std::string usage =
      "Fix virtual/spring: usage: fix ID group-ID virtual/spring k K velocity V "
      "[axis x|y|z] [tether auto|POS] [cable no|yes] [tmax T] [guide GX GY GZ] [ramp TR] "
      "[tether3d no|yes] [rotate yes|no]";
  auto fail = [&](const std::string &why) { error->all(FLERR, why.c_str()); };

  intruder::Keywords kw("Fix virtual/spring", usage,
                        {{"k", 1, nullptr}, {"velocity", 1, nullptr}, {"axis", 1, nullptr},
                         {"tether", 1, nullptr}, {"cable", 1, nullptr}, {"tmax", 1, nullptr},
                         {"guide", 3, "three coordinates GX GY GZ (m)"}, {"ramp", 1, nullptr},
                         {"tether3d", 1, nullptr}, {"rotate", 1, nullptr}});
  try {
    kw.parse(narg, arg, 3);
    params_.k = kw.number("k");
    if (params_.k <= 0.0) kw.bad_value("k", "> 0 (N/m)");
    kw.require_normal("k", params_.k);
    params_.velocity = kw.number("velocity", 0, "a number (m/s)");
    kw.require_normal("velocity", params_.velocity);
    if (kw.has("axis")) axis_ = kw.axis("axis");
    if (kw.has("tether") && strcmp(kw.value("tether"), "auto") != 0) {
      if (!intruder::parse_double(kw.value("tether"), &tether_arg_))
        kw.bad_value("tether", "'auto' or a position (m)");
      tether_given_ = true;
    }
    if (kw.has("ramp")) {
      params_.ramp = kw.number("ramp", 0, "a time >= 0 (s)");
      if (!(params_.ramp >= 0.0)) kw.bad_value("ramp", "a time >= 0 (s)");
      kw.require_normal("ramp", params_.ramp);
    }
    if (kw.has("tmax")) {
      tmax_ = kw.positive("tmax", "a positive number (N)");
      tmax_given_ = true;
    }
    if (kw.has("cable")) params_.cable = kw.yes_no("cable");
    if (kw.has("tether3d")) tether3d_ = kw.yes_no("tether3d");
    if (kw.has("rotate")) rotate_ = kw.yes_no("rotate");
    if (kw.has("guide")) {
      for (int d = 0; d < 3; d++)
        if (!intruder::parse_double(kw.value("guide", d), &guide_pt_[d]))
          kw.fail(std::string("guide ") + "xyz"[d] + " must be a number (m), got " +
                  quoted(kw.value("guide", d)));
      guide_ = true;
    }
  } catch (const intruder::ParseError &e) {
    fail(e.what());
  }
  if (axis_ == 2 && domain->dimension == 2)
    fail("Fix virtual/spring: axis z is not allowed in a 2d simulation");
  if (guide_ && tether3d_)
    fail("Fix virtual/spring: 'guide' and 'tether3d yes' exclude each other (a wire through a "
         "guide point, or a spring to a moving tether point)");

  natoms_ = group->count(igroup);
  if (natoms_ == 0)
    fail(std::string("Fix virtual/spring: group ") + quoted(arg[1]) + " has no atoms");

  dir_[axis_] = 1.0;
  find_members();
  reduce_position(0.0);  // the centre of mass (and q_ without tether3d)
  // tether3d: P starts at the centre of mass (tether auto) or at POS along the axis, at the
  // centre's other two coordinates, and keeps those
  for (int d = 0; d < 3; d++) tether_pt_[d] = rcm_[d];
  state_.tether = tether_given_ ? tether_arg_ : (tether3d_ ? rcm_[axis_] : q_);
  reduce_position(state_.tether);
  intruder::spring_prime(params_, state_, q_);
  tension_ = state_.t_prev;

  scalar_flag = 1;
  vector_flag = 1;
  size_vector = kSizeVector;
  global_freq = 1;
  extscalar = 1;
  extvector = -1;
  extlist = new int[kSizeVector];
  // T, extension, tether, x_cm, v_cm, W_spring, W_puller, E_el
  const int ext[kSizeVector] = {1, 0, 0, 0, 0, 1, 1, 1};
  for (int i = 0; i < kSizeVector; i++) extlist[i] = ext[i];
  restart_global = 1;
  time_depend = 1;
  nevery = 1;

  if (comm->me == 0) {
    char line[512];
    snprintf(line, sizeof line,
             "Fix virtual/spring %s: %ld atom(s), mass %g kg, centre of mass %g m, "
             "tether %g m along %c, K = %g N/m, V = %g m/s (reached after %g s), cable %s\n",
             id, static_cast<long>(natoms_), mass_, xcm_, state_.tether, "xyz"[axis_],
             params_.k, params_.velocity, params_.ramp, params_.cable ? "yes" : "no");
    if (screen) fputs(line, screen);
    if (logfile) fputs(line, logfile);
    if (tether3d_) {
      snprintf(line, sizeof line,
               "Fix virtual/spring %s: tether3d: T = K |P - r_cm| toward the tether point P, "
               "which moves along %c at (%g %g %g) m across it\n", id, "xyz"[axis_],
               tether_pt_[0], tether_pt_[1], tether_pt_[2]);
      if (screen) fputs(line, screen);
      if (logfile) fputs(line, logfile);
    }
    if (guide_) {
      snprintf(line, sizeof line,
               "Fix virtual/spring %s: the wire runs through the guide (%g %g %g) m, "
               "%g m from the intruder\n", id, guide_pt_[0], guide_pt_[1], guide_pt_[2], wire_);
      if (screen) fputs(line, screen);
      if (logfile) fputs(line, logfile);
    }
  }
}

/* ---------------------------------------------------------------------- */

FixVirtualSpring::~FixVirtualSpring() {
  delete[] extlist;
  extlist = nullptr;
}

/* ---------------------------------------------------------------------- */

int FixVirtualSpring::setmask() {
  int mask = 0;
  mask |= PRE_NEIGHBOR;
  mask |= POST_FORCE;
  mask |= END_OF_STEP;
  mask |= THERMO_ENERGY;
  return mask;
}

/* ---------------------------------------------------------------------- */

void FixVirtualSpring::init() {
  if (strstr(update->integrate_style, "respa"))
    error->all(FLERR, "Fix virtual/spring: run_style respa is not supported");
}

/* ----------------------------------------------------------------------
   start of every run: the atom count becomes the reference that must hold
   during the run; the work integrals restart their trapezoid from here
   without accumulating (positions may have been changed between runs).
------------------------------------------------------------------------- */

void FixVirtualSpring::setup(int /*vflag*/) {
  natoms_ = group->count(igroup);
  if (natoms_ == 0)
    error->all(FLERR, "Fix virtual/spring: the intruder group has no atoms at the start of the run");
  find_members();
  if (!rotate_) {
    if (!atom->omega_flag || !atom->torque_flag)
      error->all(FLERR, "Fix virtual/spring: rotate no needs atoms with omega and torque (atom_style sphere or granular)");
    hold_rotation(true);
  }
  reduce_position(state_.tether);
  check_resolved();
  tension_ = intruder::spring_prime(params_, state_, q_);
  apply_force();
  reduce_velocity();
}

/* ----------------------------------------------------------------------
   what the timestep must resolve (checked at the start of every run, when
   dt, the group's mass and its grains are known):
   - the intruder's period on the spring, 2 pi sqrt(m/K), at least
     kMinStepsPerPeriod steps (velocity Verlet is unstable beyond omega dt = 2
     and loses the spring's phase well before);
   - the tether's travel per step |V| dt at most kMaxTravelPerStep of the
     smallest grain diameter of the group: a faster tether drags the intruder
     through its neighbours between two contact evaluations.
------------------------------------------------------------------------- */

void FixVirtualSpring::check_resolved() {
  const double dt = update->dt;
  char msg[512];
  const double period = 2.0 * M_PI * std::sqrt(mass_ / params_.k);
  if (period < kMinStepsPerPeriod * dt) {
    snprintf(msg, sizeof msg,
             "Fix virtual/spring: k = %g N/m gives the intruder (%g kg) a period of %g s on the spring, "
             "%.3g timesteps of %g s: at least %g are needed (k <= %g N/m at this timestep)",
             params_.k, mass_, period, period / dt, dt, kMinStepsPerPeriod,
             mass_ * std::pow(2.0 * M_PI / (kMinStepsPerPeriod * dt), 2));
    error->all(FLERR, msg);
  }
  double dmin = 1e300, mine = 1e300;
  if (atom->radius_flag)
    for (int i : members_) mine = std::min(mine, 2.0 * atom->radius[i]);
  MPI_Allreduce(&mine, &dmin, 1, MPI_DOUBLE, MPI_MIN, world);
  if (dmin < 1e299 && std::fabs(params_.velocity) * dt > kMaxTravelPerStep * dmin) {
    snprintf(msg, sizeof msg,
             "Fix virtual/spring: velocity %g m/s moves the tether %g m per timestep of %g s, %.3g of "
             "the intruder's diameter %g m: at most %g of it keeps its contacts resolved "
             "(|velocity| <= %g m/s at this timestep)",
             params_.velocity, std::fabs(params_.velocity) * dt, dt,
             std::fabs(params_.velocity) * dt / dmin, dmin, kMaxTravelPerStep,
             kMaxTravelPerStep * dmin / dt);
    error->all(FLERR, msg);
  }
}

/* ----------------------------------------------------------------------
   rotate no: the intruder does not spin. Its torque is zeroed after every
   force evaluation (the contacts' torques included), so the integrator
   keeps its angular velocity, zeroed at the start of each run, at 0.
------------------------------------------------------------------------- */

void FixVirtualSpring::hold_rotation(bool zero_omega) {
  double **torque = atom->torque;
  double **omega = atom->omega;
  for (const int i : members_) {
    for (int d = 0; d < 3; d++) {
      torque[i][d] = 0.0;
      if (zero_omega) omega[i][d] = 0.0;
    }
  }
}

/* ----------------------------------------------------------------------
   atoms change their local index only when they are exchanged or sorted,
   which happens right before pre_neighbor(); between reneighborings the
   per-step loops visit the group's atoms only
------------------------------------------------------------------------- */

void FixVirtualSpring::find_members() {
  members_.clear();
  int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++)
    if (mask[i] & groupbit) members_.push_back(i);
}

void FixVirtualSpring::setup_pre_neighbor() { find_members(); }

void FixVirtualSpring::pre_neighbor() { find_members(); }

/* ---------------------------------------------------------------------- */

double FixVirtualSpring::tether_step(double dt) const {
  return params_.ramp > 0.0
      ? intruder::tether_travel(params_, state_.elapsed + dt) - intruder::tether_travel(params_, state_.elapsed)
      : params_.velocity * dt;
}

/* ----------------------------------------------------------------------
   tether3d: the core integrates W_spring = int T dq and W_puller = int T ds
   (s the tether's position along the axis), with q = s - |P - r|. Since
   dq = ds (1 - u_a) + u.dr (u the unit vector toward P, u_a its axial part),
   both exceed the true works int T u.dr and int T u_a ds by int T (1 - u_a) ds;
   subtracting that (trapezoid, u_a averaged over the step) from both keeps
   W_puller - W_spring = E_el exact and makes each the work of its end.
------------------------------------------------------------------------- */

void FixVirtualSpring::post_force(int /*vflag*/) {
  const double ds = tether_step(update->dt);
  const double t_old = state_.t_prev, ua_old = dir_[axis_];
  reduce_position(state_.tether + ds);
  tension_ = intruder::spring_advance(params_, state_, update->dt, q_);
  if (tether3d_) {
    const double excess = 0.5 * (t_old + tension_) * (1.0 - 0.5 * (ua_old + dir_[axis_])) * ds;
    state_.w_spring -= excess;
    state_.w_puller -= excess;
  }
  if (tmax_ > 0.0 && std::fabs(tension_) > tmax_) {
    char msg[256];
    snprintf(msg, sizeof msg,
             "Fix virtual/spring: |T| = %g N exceeds tmax = %g N at step %ld (extension %g m): "
             "the intruder is jammed or the run is unstable",
             tension_, tmax_, static_cast<long>(update->ntimestep), state_.tether - q_);
    error->all(FLERR, msg);
  }
  apply_force();
  if (!rotate_) hold_rotation(false);
}

/* ----------------------------------------------------------------------
   the centre-of-mass velocity after final_integrate, for output
------------------------------------------------------------------------- */

void FixVirtualSpring::end_of_step() { reduce_velocity(); }

/* ----------------------------------------------------------------------
   one reduction for mass, first moments (unwrapped) and atom count; then
   the spring coordinate q and the direction of the force
------------------------------------------------------------------------- */

void FixVirtualSpring::reduce_position(double tether) {
  double **x = atom->x;
  tagint *image = atom->image;
  double *rmass = atom->rmass;
  double *mass = atom->mass;
  int *type = atom->type;

  double local[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
  double unwrap[3];
  for (const int i : members_) {
    const double m = rmass ? rmass[i] : mass[type[i]];
    domain->unmap(x[i], image[i], unwrap);
    local[0] += m;
    local[1] += m * unwrap[0];
    local[2] += m * unwrap[1];
    local[3] += m * unwrap[2];
    local[4] += 1.0;
  }
  double global[5];
  MPI_Allreduce(local, global, 5, MPI_DOUBLE, MPI_SUM, world);

  const bigint n = static_cast<bigint>(global[4] + 0.5);
  if (n != natoms_) {
    char msg[256];
    snprintf(msg, sizeof msg,
             "Fix virtual/spring: the intruder group has %ld of its %ld atom(s) at step %ld "
             "(it left the box?); a centre of mass cannot be computed",
             static_cast<long>(n), static_cast<long>(natoms_),
             static_cast<long>(update->ntimestep));
    error->all(FLERR, msg);
  }
  if (!(global[0] > 0.0))
    error->all(FLERR, "Fix virtual/spring: the intruder group has zero mass");
  mass_ = global[0];
  for (int d = 0; d < 3; d++) rcm_[d] = global[1 + d] / global[0];
  xcm_ = rcm_[axis_];
  if (tether3d_) {
    tether_pt_[axis_] = tether;
    double d2 = 0.0, u[3];
    for (int d = 0; d < 3; d++) {
      u[d] = tether_pt_[d] - rcm_[d];
      d2 += u[d] * u[d];
    }
    const double dist = std::sqrt(d2);
    // at the tether point itself (the start) T = 0 and the direction is that of the drag
    for (int d = 0; d < 3; d++) dir_[d] = dist > 1e-12 ? u[d] / dist : (d == axis_ ? 1.0 : 0.0);
    if (!(dist > 1e-12) && tether < rcm_[axis_]) dir_[axis_] = -1.0;
    q_ = tether - dist;
    return;
  }
  if (!guide_) {
    q_ = xcm_;
    return;
  }
  double d2 = 0.0;
  for (int d = 0; d < 3; d++) {
    dir_[d] = guide_pt_[d] - rcm_[d];
    d2 += dir_[d] * dir_[d];
  }
  wire_ = std::sqrt(d2);
  if (!(wire_ > 1e-9)) {
    char msg[256];
    snprintf(msg, sizeof msg,
             "Fix virtual/spring: the intruder reached the guide point at step %ld; "
             "the direction of the wire is undefined", static_cast<long>(update->ntimestep));
    error->all(FLERR, msg);
  }
  for (int d = 0; d < 3; d++) dir_[d] /= wire_;
  q_ = guide_pt_[axis_] - wire_;
}

/* ---------------------------------------------------------------------- */

void FixVirtualSpring::reduce_velocity() {
  double **v = atom->v;
  double *rmass = atom->rmass;
  double *mass = atom->mass;
  int *type = atom->type;

  double local = 0.0;
  for (const int i : members_) local += (rmass ? rmass[i] : mass[type[i]]) * v[i][axis_];
  double global = 0.0;
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, world);
  vcm_ = global / mass_;
}

/* ---------------------------------------------------------------------- */

void FixVirtualSpring::apply_force() {
  double **f = atom->f;
  double *rmass = atom->rmass;
  double *mass = atom->mass;
  int *type = atom->type;
  const double per_mass = tension_ / mass_;
  for (const int i : members_) {
    const double fi = per_mass * (rmass ? rmass[i] : mass[type[i]]);
    for (int d = 0; d < 3; d++) f[i][d] += fi * dir_[d];
  }
}

void FixVirtualSpring::force_on(int i, double fi[3]) const {
  for (int d = 0; d < 3; d++) fi[d] = 0.0;
  if (!(atom->mask[i] & groupbit) || mass_ <= 0.0) return;
  const double t = tension_ / mass_ * (atom->rmass ? atom->rmass[i] : atom->mass[atom->type[i]]);
  for (int d = 0; d < 3; d++) fi[d] = t * dir_[d];
}

/* ----------------------------------------------------------------------
   scalar: the tension T; with fix_modify energy yes LIGGGHTS adds every
   fix's scalar to the potential energy, so the scalar is then E_el.
------------------------------------------------------------------------- */

double FixVirtualSpring::compute_scalar() {
  if (thermo_energy) return intruder::spring_energy(params_, state_.tether - q_);
  return tension_;
}

/* ---------------------------------------------------------------------- */

double FixVirtualSpring::compute_vector(int n) {
  const double extension = state_.tether - q_;
  switch (n) {
    case 0: return tension_;
    case 1: return extension;
    case 2: return state_.tether;
    case 3: return xcm_;
    case 4: return vcm_;
    case 5: return state_.w_spring;
    case 6: return state_.w_puller;
    case 7: return intruder::spring_energy(params_, extension);
    default: return 0.0;
  }
}

/* ---------------------------------------------------------------------- */

void FixVirtualSpring::write_restart(FILE *fp) {
  double list[R_SIZE];
  list[R_VERSION] = kRestartVersion;
  list[R_AXIS] = axis_;
  list[R_K] = params_.k;
  list[R_VELOCITY] = params_.velocity;
  list[R_CABLE] = params_.cable ? 1.0 : 0.0;
  list[R_TETHER] = state_.tether;
  list[R_ELAPSED] = state_.elapsed;
  list[R_WSPRING] = state_.w_spring;
  list[R_WPULLER] = state_.w_puller;
  list[R_GUIDE] = guide_ ? 1.0 : 0.0;
  list[R_RAMP] = params_.ramp;
  list[R_TMAX] = tmax_;
  for (int d = 0; d < 3; d++) list[R_GX + d] = guide_pt_[d];
  list[R_T3D] = tether3d_ ? 1.0 : 0.0;
  for (int d = 0; d < 3; d++) list[R_PX + d] = tether_pt_[d];
  if (comm->me == 0) {
    int size = R_SIZE * sizeof(double);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list, sizeof(double), R_SIZE, fp);
  }
}

/* ----------------------------------------------------------------------
   the tether position, the integrals and tmax continue from the restart
   file; K, V and cable are taken from the new fix command (a warning if
   changed). An explicit `tether POS` or `tmax T` in the new command wins over
   the stored value (with a warning naming both). The version is read first:
   it fixes how many fields follow.
------------------------------------------------------------------------- */

void FixVirtualSpring::restart(char *buf) {
  double version = 0.0;
  memcpy(&version, buf, sizeof version);
  int fields = 0;
  if (version == kRestartVersion) fields = R_SIZE;
  else if (version == 3.0) fields = kSizeVersion3;
  else if (version == 2.0) fields = kSizeVersion2;
  else {
    char msg[256];
    snprintf(msg, sizeof msg,
             "Fix virtual/spring: restart data of an unknown version %g (this package reads "
             "versions 2, 3 and %g): the restart file was written by another version of the package",
             version, kRestartVersion);
    error->all(FLERR, msg);
  }
  double list[R_SIZE];
  for (int i = 0; i < R_SIZE; i++) list[i] = 0.0;
  memcpy(list, buf, fields * sizeof(double));
  static const char *const kFieldNames[R_SIZE] = {
      "version", "axis", "k", "velocity", "cable", "tether", "elapsed", "W_spring", "W_puller",
      "guide", "guide x", "guide y", "guide z", "ramp", "tmax", "tether3d", "tether point x",
      "tether point y", "tether point z"};
  for (int i = 0; i < fields; i++)
    if (!std::isfinite(list[i])) {
      char msg[256];
      snprintf(msg, sizeof msg,
               "Fix virtual/spring: the restart file's spring state holds %s = %g: a run cannot "
               "continue from a non-finite state (the run that wrote it had gone unstable, or the "
               "file is damaged)", kFieldNames[i], list[i]);
      error->all(FLERR, msg);
    }
  if (static_cast<int>(list[R_AXIS]) != axis_)
    error->all(FLERR, "Fix virtual/spring: axis differs from the one in the restart file");
  if (list[R_K] != params_.k || list[R_VELOCITY] != params_.velocity ||
      (list[R_CABLE] != 0.0) != params_.cable || list[R_RAMP] != params_.ramp)
    error->warning(FLERR, "Fix virtual/spring: k, velocity, cable or ramp differ from the restart file; "
                          "the new values apply from now on");
  char msg[512];
  if (tether_given_) {
    snprintf(msg, sizeof msg,
             "Fix virtual/spring: tether %g m given explicitly replaces the restart file's "
             "tether %g m (the tension jumps)", state_.tether, list[R_TETHER]);
    if (state_.tether != list[R_TETHER]) error->warning(FLERR, msg);
  } else {
    state_.tether = list[R_TETHER];
  }
  if (!tmax_given_) {
    tmax_ = list[R_TMAX];
  } else if (list[R_TMAX] > 0.0 && list[R_TMAX] != tmax_) {
    snprintf(msg, sizeof msg, "Fix virtual/spring: tmax %g N replaces the restart file's tmax %g N",
             tmax_, list[R_TMAX]);
    error->warning(FLERR, msg);
  }
  state_.elapsed = list[R_ELAPSED];
  state_.w_spring = list[R_WSPRING];
  state_.w_puller = list[R_WPULLER];
  bool same_guide = (list[R_GUIDE] != 0.0) == guide_;
  for (int d = 0; d < 3 && guide_; d++) same_guide = same_guide && list[R_GX + d] == guide_pt_[d];
  if (!same_guide)
    error->warning(FLERR, "Fix virtual/spring: the guide differs from the restart file; "
                          "the tension jumps to that of the new wire path");
  if ((list[R_T3D] != 0.0) != tether3d_)
    error->all(FLERR, "Fix virtual/spring: tether3d differs from the restart file");
  if (tether3d_)
    for (int d = 0; d < 3; d++)
      if (d != axis_) tether_pt_[d] = list[R_PX + d];
  reduce_position(state_.tether);
  intruder::spring_prime(params_, state_, q_);
  tension_ = state_.t_prev;
  if (comm->me == 0) {
    char tmax_text[64] = "none";
    if (tmax_ > 0.0) snprintf(tmax_text, sizeof tmax_text, "%g N", tmax_);
    snprintf(msg, sizeof msg,
             "Fix virtual/spring %s: continues from the restart file: tether %g m, %g s elapsed, "
             "W_spring %g J, W_puller %g J, tmax %s\n",
             id, state_.tether, state_.elapsed, state_.w_spring, state_.w_puller, tmax_text);
    if (screen) fputs(msg, screen);
    if (logfile) fputs(msg, logfile);
  }
}
