/* ----------------------------------------------------------------------
   fix intruder/work/state (internal, created by compute intruder/work)

   Contact forces. After a step's forces are complete, atom->f holds the
   contact forces (grain-grain from pair gran, grain-wall from fix wall/gran)
   plus the forces that are not contacts: gravity (m g) and the virtual
   springs (T m_i / M on their groups). This fix subtracts those two, which
   it knows exactly, and takes the wall part from fix wall/gran's own
   per-atom store (store_force yes):
       F_contact,i = f_i - m_i g - F_spring,i,   F_intr = F_contact - F_wall
   For these sums that is the same as adding up the pair style's per-contact
   forces (it adds exactly those to f), without the cost of storing every
   contact (measured: +80 % loop time). Any other fix that adds forces would
   make the subtraction wrong, so init() refuses to run with one and names it.
   atom->torque holds contact torques only (gravity and springs exert none).

   Work of a force under velocity-Verlet. The kicks that use the force F_n of
   step n are  v_{n-1/2} -> v_n  and  v_n -> v_{n+1/2};  together they change
   the kinetic energy by  dt/2 F_n.(v_{n-1/2} + v_n)/2 + dt/2 F_n.(v_n + v_{n+1/2})/2
   = dt F_n.v_n  exactly (v_{n-1/2} + v_{n+1/2} = 2 v_n because both half
   kicks use the same total force). The same holds for torques and angular
   velocities under nve/sphere. So the work of any subset of forces, in the
   integrator's own bookkeeping, is the sum over steps of dt (F.v + tau.w) at
   the end of the step; the trapezoid rule used here differs from it only by
   half a step at the two ends. The closure residual of the audit then checks
   this bookkeeping: the kinetic and potential energies measured from the
   state against the work of the spring, gravity and the contacts.
------------------------------------------------------------------------- */

#include "fix_intruder_work.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix_gravity.h"
#include "fix_property_atom.h"
#include "fix_property_global.h"
#include "fix_virtual_spring.h"
#include "fix_wall_gran.h"
#include "force.h"
#include "group.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "pair_gran.h"
#include "update.h"

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {

const double kRestartVersion = 1.0;
enum RestartField {
  R_VERSION, R_AUDIT, R_REFERENCED,
  R_KE_INTR, R_PE_INTR, R_KE_ALL, R_PE_ALL, R_E_CONTACT, R_W_SPRING, R_W_PULLER, R_E_SPRING,
  R_LITERAL, R_CONTACT_WORK, R_SIZE
};

// LIGGGHTS' nve/sphere uses the solid-sphere moment of inertia
const double kInertiaFactor = 0.4;

}  // namespace

/* ---------------------------------------------------------------------- */

FixIntruderWork::FixIntruderWork(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), spring_id_(nullptr), audit_(false), spring_(nullptr), pair_(nullptr),
      gravity_groupbit_(0), referenced_(false), n_contacts_(0.0), f_wall_(0.0) {
  if (narg != 5) error->all(FLERR, "Fix intruder/work/state is internal to compute intruder/work");
  spring_id_ = new char[strlen(arg[3]) + 1];
  strcpy(spring_id_, arg[3]);
  audit_ = strcmp(arg[4], "1") == 0;
  f_intr_[0] = f_intr_[1] = f_intr_[2] = 0.0;
  gravity_[0] = gravity_[1] = gravity_[2] = 0.0;

  if (!atom->sphere_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Compute intruder/work requires a granular atom style (radius, omega, torque)");
  pair_ = dynamic_cast<PairGran *>(force->pair_match("gran", 0));
  if (!pair_)
    error->all(FLERR, "Compute intruder/work requires pair_style gran to be defined before it");

  restart_global = 1;
  nevery = 1;
}

FixIntruderWork::~FixIntruderWork() { delete[] spring_id_; }

int FixIntruderWork::setmask() { return PRE_NEIGHBOR | END_OF_STEP; }

/* ---------------------------------------------------------------------- */

void FixIntruderWork::init() {
  spring_ = dynamic_cast<FixVirtualSpring *>(modify->find_fix_id(spring_id_));
  if (!spring_)
    error->all(FLERR, (std::string("Compute intruder/work: fix ") + spring_id_ +
                       " (of style virtual/spring) no longer exists").c_str());
  springs_.clear();
  for (int i = 0; i < modify->nfix; i++)
    if (FixVirtualSpring *s = dynamic_cast<FixVirtualSpring *>(modify->fix[i])) springs_.push_back(s);
  check_forces();

  wall_forces_.clear();
  for (int i = 0; i < modify->nfix; i++) {
    if (strncmp(modify->fix[i]->style, "wall/gran", 9) != 0) continue;
    FixWallGran *wall = dynamic_cast<FixWallGran *>(modify->fix[i]);
    if (!wall || !wall->store_force() || !wall->fix_wallforce())
      error->all(FLERR, (std::string("Compute intruder/work: fix ") + modify->fix[i]->id +
                         " (wall/gran) needs the keyword 'store_force yes' so that wall contact "
                         "forces can be read").c_str());
    wall_forces_.push_back(wall->fix_wallforce());
  }

  gravity_[0] = gravity_[1] = gravity_[2] = 0.0;
  int ngravity = 0;
  for (int i = 0; i < modify->nfix; i++) {
    if (strcmp(modify->fix[i]->style, "gravity") != 0) continue;
    if (++ngravity > 1)
      error->all(FLERR, "Compute intruder/work supports at most one fix gravity");
    static_cast<FixGravity *>(modify->fix[i])->get_gravity(gravity_);
    gravity_groupbit_ = modify->fix[i]->groupbit;
  }

  if (audit_) {
    if (pair_->dnum_pair() != 3)
      error->all(FLERR, "Compute intruder/work audit yes supports contact models whose only "
                        "history is the tangential shear (hertz or hooke, tangential history)");
    setup_materials();
  }
}

/* ----------------------------------------------------------------------
   the forces on the atoms must be contacts, gravity and virtual springs only
------------------------------------------------------------------------- */

void FixIntruderWork::check_forces() {
  const int force_stages = PRE_FORCE | POST_FORCE | POST_FORCE_RESPA | MIN_POST_FORCE;
  // fixes that touch the force stages without adding forces other than contacts
  const char *harmless[] = {"gravity", "virtual/spring", "intruder/work/state", "contactproperty/atom",
                            "contacthistory", "property/atom", "property/global"};
  for (int i = 0; i < modify->nfix; i++) {
    if (!(modify->fmask[i] & force_stages)) continue;
    const char *st = modify->fix[i]->style;
    bool ok = strncmp(st, "wall/gran", 9) == 0;
    for (const char *h : harmless) ok = ok || strcmp(st, h) == 0;
    if (!ok)
      error->all(FLERR, (std::string("Compute intruder/work: fix ") + modify->fix[i]->id + " (" + st +
                         ") may add forces that are not contacts; the compute separates contact "
                         "forces from gravity and virtual springs only").c_str());
  }
}

/* ----------------------------------------------------------------------
   grains that can touch the intruder: within r_i + r_j + skin at the
   reneighboring (atoms move less than skin/2 before the next one, as the
   neighbour lists assume), so the per-step count looks at these only
------------------------------------------------------------------------- */

void FixIntruderWork::find_candidates() {
  intruder_local_.clear();
  candidates_.clear();
  double **x = atom->x;
  double *radius = atom->radius;
  int *mask = atom->mask;
  const int nlocal = atom->nlocal, nall = atom->nlocal + atom->nghost;
  for (int i = 0; i < nlocal; i++)
    if (mask[i] & groupbit) intruder_local_.push_back(i);
  if (intruder_local_.empty()) return;
  double rmax = 0.0;
  for (int j = 0; j < nall; j++) rmax = std::max(rmax, radius[j]);
  for (const int i : intruder_local_)
    for (int j = 0; j < nall; j++) {
      if (j == i) continue;
      const double dx = x[j][0] - x[i][0], dy = x[j][1] - x[i][1], dz = x[j][2] - x[i][2];
      const double reach = radius[i] + rmax + neighbor->skin;
      if (dx * dx + dy * dy + dz * dz < reach * reach) candidates_.push_back(j);
    }
}

void FixIntruderWork::setup_pre_neighbor() { find_candidates(); }

void FixIntruderWork::pre_neighbor() { find_candidates(); }

int FixIntruderWork::count_contacts() const {
  double **x = atom->x;
  double *radius = atom->radius;
  int n = 0;
  for (const int i : intruder_local_)
    for (const int j : candidates_) {
      if (j == i) continue;
      const double dx = x[j][0] - x[i][0], dy = x[j][1] - x[i][1], dz = x[j][2] - x[i][2];
      const double reach = radius[i] + radius[j];
      if (dx * dx + dy * dy + dz * dz < reach * reach) n++;
    }
  return n;
}

/* ---------------------------------------------------------------------- */

void FixIntruderWork::setup_materials() {
  const int nt = atom->ntypes;
  Fix *fy = modify->find_fix_property("youngsModulus", "property/global", "peratomtype", nt, 0, style);
  Fix *fp = modify->find_fix_property("poissonsRatio", "property/global", "peratomtype", nt, 0, style);
  FixPropertyGlobal *ym = dynamic_cast<FixPropertyGlobal *>(fy);
  FixPropertyGlobal *pr = dynamic_cast<FixPropertyGlobal *>(fp);
  if (!ym || !pr)
    error->all(FLERR, "Compute intruder/work audit yes needs fix property/global youngsModulus "
                      "and poissonsRatio");
  y_eff_.assign((nt + 1) * (nt + 1), 0.0);
  g_eff_.assign((nt + 1) * (nt + 1), 0.0);
  for (int i = 1; i <= nt; i++)
    for (int j = 1; j <= nt; j++) {
      const double ei = ym->compute_vector(i - 1), ej = ym->compute_vector(j - 1);
      const double ni = pr->compute_vector(i - 1), nj = pr->compute_vector(j - 1);
      y_eff_[i * (nt + 1) + j] = intruder::effective_young(ei, ni, ej, nj);
      g_eff_[i * (nt + 1) + j] = intruder::effective_shear(ei, ni, ej, nj);
    }
}

/* ----------------------------------------------------------------------
   F_intr, its contact count, the wall force on the intruder and (audit)
   the power of all contact forces and torques on all grains, right now
------------------------------------------------------------------------- */

void FixIntruderWork::measure(double *power) {
  const int nlocal = atom->nlocal;
  int *mask = atom->mask;
  double **f = atom->f;
  double **v = atom->v;
  double **omega = atom->omega;
  double **torque = atom->torque;
  double *rmass = atom->rmass;
  const int axis = spring_->axis();
  const int nwalls = static_cast<int>(wall_forces_.size());

  // contact force on atom i: the total minus gravity and the springs
  auto contact_force = [&](int i, double fc[3]) {
    const double mg = (mask[i] & gravity_groupbit_) ? rmass[i] : 0.0;
    for (int d = 0; d < 3; d++) fc[d] = f[i][d] - mg * gravity_[d];
    double fs[3];
    for (const FixVirtualSpring *s : springs_) {
      s->force_on(i, fs);
      for (int d = 0; d < 3; d++) fc[d] -= fs[d];
    }
  };

  double local[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  double fc[3];
  for (const int i : intruder_local_) {  // cached at reneighboring
    contact_force(i, fc);
    double fw[3] = {0.0, 0.0, 0.0};
    for (int w = 0; w < nwalls; w++)
      for (int d = 0; d < 3; d++) fw[d] += wall_forces_[w]->array_atom[i][d];
    for (int d = 0; d < 3; d++) local[d] += fc[d] - fw[d];
    local[4] += fw[axis];
  }
  if (audit_)
    for (int i = 0; i < nlocal; i++) {
      contact_force(i, fc);
      local[5] += fc[0] * v[i][0] + fc[1] * v[i][1] + fc[2] * v[i][2] + torque[i][0] * omega[i][0] +
                  torque[i][1] * omega[i][1] + torque[i][2] * omega[i][2];
    }
  local[3] = count_contacts();
  double global[6];
  MPI_Allreduce(local, global, 6, MPI_DOUBLE, MPI_SUM, world);
  f_intr_[0] = global[0];
  f_intr_[1] = global[1];
  f_intr_[2] = global[2];
  n_contacts_ = global[3];
  f_wall_ = global[4];
  *power = global[5];
}

/* ----------------------------------------------------------------------
   elastic energy of the grain-grain contacts held by this rank: every pair
   of the granular neighbour list that overlaps; with newton off a pair with
   a ghost partner is held by both owners, so it counts half on each
------------------------------------------------------------------------- */

double FixIntruderWork::contact_energy_local() {
  NeighList *list = pair_->list;
  NeighList *history = pair_->listgranhistory;
  if (!list || !history) return 0.0;
  const int nt = atom->ntypes;
  const int dnum = pair_->dnum();
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double *radius = atom->radius;
  int *type = atom->type;

  double energy = 0.0;
  for (int ii = 0; ii < list->inum; ii++) {
    const int i = list->ilist[ii];
    const int *jlist = list->firstneigh[i];
    const double *hist = history->firstdouble[i];
    for (int jj = 0; jj < list->numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const double dx = x[i][0] - x[j][0], dy = x[i][1] - x[j][1], dz = x[i][2] - x[j][2];
      const double rsq = dx * dx + dy * dy + dz * dz, reach = radius[i] + radius[j];
      if (rsq >= reach * reach) continue;
      const double overlap = reach - std::sqrt(rsq);
      const double r_eff = radius[i] * radius[j] / (radius[i] + radius[j]);
      const int k = type[i] * (nt + 1) + type[j];
      const double *s = &hist[dnum * jj];  // tangential shear displacement, offset 0
      const double s2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
      const double e = intruder::hertz_normal_energy(y_eff_[k], r_eff, overlap) +
                       intruder::hertz_tangential_energy(g_eff_[k], r_eff, overlap, s2);
      energy += (j < nlocal) ? e : 0.5 * e;
    }
  }
  return energy;
}

/* ---------------------------------------------------------------------- */

FixIntruderWork::Energies FixIntruderWork::energies(bool with_contacts) {
  const int nlocal = atom->nlocal;
  int *mask = atom->mask;
  double **x = atom->x;
  double **v = atom->v;
  double **omega = atom->omega;
  double *rmass = atom->rmass;
  double *radius = atom->radius;
  tagint *image = atom->image;

  double local[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
  double unwrap[3];
  // without the audit only the intruder's energies are needed
  for (int i = 0; i < nlocal; i++) {
    if (!with_contacts && !(mask[i] & groupbit)) continue;
    const double m = rmass[i];
    const double inertia = kInertiaFactor * m * radius[i] * radius[i];
    const double ke = 0.5 * m * (v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2]) +
                      0.5 * inertia *
                          (omega[i][0] * omega[i][0] + omega[i][1] * omega[i][1] +
                           omega[i][2] * omega[i][2]);
    domain->unmap(x[i], image[i], unwrap);
    const double pe = (mask[i] & gravity_groupbit_)
                          ? -m * (gravity_[0] * unwrap[0] + gravity_[1] * unwrap[1] + gravity_[2] * unwrap[2])
                          : 0.0;
    if (mask[i] & groupbit) {
      local[0] += ke;
      local[1] += pe;
    }
    local[2] += ke;
    local[3] += pe;
  }
  if (with_contacts) local[4] = contact_energy_local();
  double global[5];
  MPI_Allreduce(local, global, 5, MPI_DOUBLE, MPI_SUM, world);
  return {global[0], global[1], global[2], global[3], global[4]};
}

/* ----------------------------------------------------------------------
   first run after creation: take the reference state; every run: restart
   the trapezoids at the current values without accumulating
------------------------------------------------------------------------- */

void FixIntruderWork::setup(int /*vflag*/) {
  double power = 0.0;
  measure(&power);
  if (!referenced_) {
    const Energies e = energies(audit_);
    ref_.ke_intruder = e.ke_intruder;
    ref_.pe_intruder = e.pe_intruder;
    ref_.ke_all = e.ke_all;
    ref_.pe_all = e.pe_all;
    ref_.e_contact = e.e_contact;
    ref_.w_spring = spring_->state().w_spring;
    ref_.w_puller = spring_->state().w_puller;
    ref_.e_spring = spring_->compute_vector(7);
    referenced_ = true;
  }
  literal_.prime(f_intr_[spring_->axis()], spring_->intruder_position());
  contact_work_.prime(power);
}

/* ---------------------------------------------------------------------- */

void FixIntruderWork::end_of_step() {
  double power = 0.0;
  measure(&power);
  literal_.add(f_intr_[spring_->axis()], spring_->intruder_position());
  if (audit_) contact_work_.add(power, update->dt);
}

/* ---------------------------------------------------------------------- */

void FixIntruderWork::write_restart(FILE *fp) {
  double list[R_SIZE];
  list[R_VERSION] = kRestartVersion;
  list[R_AUDIT] = audit_ ? 1.0 : 0.0;
  list[R_REFERENCED] = referenced_ ? 1.0 : 0.0;
  list[R_KE_INTR] = ref_.ke_intruder;
  list[R_PE_INTR] = ref_.pe_intruder;
  list[R_KE_ALL] = ref_.ke_all;
  list[R_PE_ALL] = ref_.pe_all;
  list[R_E_CONTACT] = ref_.e_contact;
  list[R_W_SPRING] = ref_.w_spring;
  list[R_W_PULLER] = ref_.w_puller;
  list[R_E_SPRING] = ref_.e_spring;
  list[R_LITERAL] = literal_.value;
  list[R_CONTACT_WORK] = contact_work_.value;
  if (comm->me == 0) {
    int size = R_SIZE * sizeof(double);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list, sizeof(double), R_SIZE, fp);
  }
}

void FixIntruderWork::restart(char *buf) {
  // the version first: it fixes how many fields follow
  double version = 0.0;
  memcpy(&version, buf, sizeof version);
  if (version != kRestartVersion) {
    char msg[256];
    snprintf(msg, sizeof msg,
             "Compute intruder/work: restart data of an unknown version %g (this package reads "
             "version %g): the restart file was written by another version of the package",
             version, kRestartVersion);
    error->all(FLERR, msg);
  }
  double list[R_SIZE];
  memcpy(list, buf, sizeof list);
  if ((list[R_AUDIT] != 0.0) != audit_)
    error->all(FLERR, "Compute intruder/work: the audit keyword differs from the restart file");
  referenced_ = list[R_REFERENCED] != 0.0;
  ref_.ke_intruder = list[R_KE_INTR];
  ref_.pe_intruder = list[R_PE_INTR];
  ref_.ke_all = list[R_KE_ALL];
  ref_.pe_all = list[R_PE_ALL];
  ref_.e_contact = list[R_E_CONTACT];
  ref_.w_spring = list[R_W_SPRING];
  ref_.w_puller = list[R_W_PULLER];
  ref_.e_spring = list[R_E_SPRING];
  literal_.value = list[R_LITERAL];
  contact_work_.value = list[R_CONTACT_WORK];
}
