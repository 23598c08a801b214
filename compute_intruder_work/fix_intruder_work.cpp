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

// version 2 appended the two dissipation integrals of the readings; version 1 is read
const double kRestartVersion = 2.0;
enum RestartField {
  R_VERSION, R_AUDIT, R_REFERENCED,
  R_KE_INTR, R_PE_INTR, R_KE_ALL, R_PE_ALL, R_E_CONTACT, R_W_SPRING, R_W_PULLER, R_E_SPRING,
  R_LITERAL, R_CONTACT_WORK, R_SIZE_V1, R_D_VISC = R_SIZE_V1, R_D_FRIC, R_SIZE
};

// LIGGGHTS' nve/sphere uses the solid-sphere moment of inertia
const double kInertiaFactor = 0.4;

}  // namespace

/* ---------------------------------------------------------------------- */

FixIntruderWork::FixIntruderWork(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), spring_id_(nullptr), audit_(false), readings_(false), spring_(nullptr),
      pair_(nullptr), gravity_groupbit_(0), referenced_(false), n_contacts_(0.0), f_wall_(0.0) {
  if (narg != 5 && narg != 6)
    error->all(FLERR, "Fix intruder/work/state is internal to compute intruder/work");
  spring_id_ = new char[strlen(arg[3]) + 1];
  strcpy(spring_id_, arg[3]);
  audit_ = strcmp(arg[4], "1") == 0;
  readings_ = narg == 6 && strcmp(arg[5], "1") == 0;
  f_intr_[0] = f_intr_[1] = f_intr_[2] = 0.0;
  f_damp_[0] = f_damp_[1] = f_damp_[2] = 0.0;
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

int FixIntruderWork::setmask() { return PRE_NEIGHBOR | POST_FORCE | END_OF_STEP; }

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

  if (audit_ || readings_) {
    if (pair_->dnum_pair() != 3)
      error->all(FLERR, "Compute intruder/work audit yes and readings yes support contact models "
                        "whose only history is the tangential shear (hertz, tangential history)");
    setup_materials();
  }
}

/* ----------------------------------------------------------------------
   the forces on the atoms must be contacts, gravity and virtual springs only
------------------------------------------------------------------------- */

void FixIntruderWork::check_forces() {
  const int force_stages = PRE_FORCE | POST_FORCE | POST_FORCE_RESPA | MIN_POST_FORCE;
  // fixes that touch the force stages without adding forces other than contacts
  // (contact/tap, of compute force/chains, puts the forces and torques back
  // bit for bit after its dry run of the pair evaluation)
  const char *harmless[] = {"gravity", "virtual/spring", "intruder/work/state", "contactproperty/atom",
                            "contacthistory", "property/atom", "property/global", "contact/tap"};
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
  if (!readings_) return;
  Fix *fe = modify->find_fix_property("coefficientRestitution", "property/global", "peratomtypepair",
                                      nt, nt, style);
  Fix *fm = modify->find_fix_property("coefficientFriction", "property/global", "peratomtypepair",
                                      nt, nt, style);
  FixPropertyGlobal *cr = dynamic_cast<FixPropertyGlobal *>(fe);
  FixPropertyGlobal *cf = dynamic_cast<FixPropertyGlobal *>(fm);
  if (!cr || !cf)
    error->all(FLERR, "Compute intruder/work readings yes needs fix property/global "
                      "coefficientRestitution and coefficientFriction (peratomtypepair)");
  beta_.assign((nt + 1) * (nt + 1), 0.0);
  mu_.assign((nt + 1) * (nt + 1), 0.0);
  for (int i = 1; i <= nt; i++)
    for (int j = 1; j <= nt; j++) {
      const double e = cr->compute_array(i - 1, j - 1), le = std::log(e);
      beta_[i * (nt + 1) + j] = le / std::sqrt(le * le + M_PI * M_PI);
      mu_[i * (nt + 1) + j] = cf->compute_array(i - 1, j - 1);
    }
}

/* ----------------------------------------------------------------------
   the stored tangential shear of the contact of local atom i with atom j
   (local or ghost), from the pair style's history: a pair sits in the list
   of i, or (j local) in that of j; nullptr if neither holds it
------------------------------------------------------------------------- */

const double *FixIntruderWork::stored_shear(int i, int j) const {
  NeighList *list = pair_->list;
  NeighList *history = pair_->listgranhistory;
  if (!list || !history) return nullptr;
  const int dnum = pair_->dnum();
  auto find = [&](int a, int b) -> const double * {
    const int *jlist = list->firstneigh[a];
    for (int jj = 0; jj < list->numneigh[a]; jj++)
      if ((jlist[jj] & NEIGHMASK) == b) return &history->firstdouble[a][dnum * jj];
    return nullptr;
  };
  const double *s = find(i, j);
  if (!s && j < atom->nlocal) s = find(j, i);
  return s;
}

/* ----------------------------------------------------------------------
   readings: the dashpot part of the contact force on the intruder and the
   power dissipated at its contacts, from the state the pair style used in
   this step (post_force: x_{n+1}, v_{n+1/2}), with LIGGGHTS 3.8's
   model hertz tangential history (normal_model_hertz.h,
   tangential_model_history.h, surface_model_default.h):
     k_n = 4/3 Y* sqrt(R* d), S_n = 2 Y* sqrt(R* d), S_t = 8 G* sqrt(R* d)
     gamma_n,t = -2 sqrt(5/6) beta sqrt(S_n,t m*),  beta = ln e / sqrt(ln^2 e + pi^2)
     F_n,damp = -gamma_n v_n   (along n, always)
     F_t,damp = -gamma_t v_tr  (only while the contact sticks: k_t |s| < mu |F_n|)
   dissipated power: gamma_n v_n^2 + gamma_t |v_tr|^2 (sticking), and the
   sliding friction -F_t . v_tr while it slides. Contacts with walls are not
   counted (the intruder runs far from the base).
------------------------------------------------------------------------- */

void FixIntruderWork::measure_damping(double *p_visc, double *p_fric) {
  double **x = atom->x;
  double **v = atom->v;
  double **omega = atom->omega;
  double *radius = atom->radius;
  double *rmass = atom->rmass;
  int *type = atom->type;
  const int nt = atom->ntypes;
  const double sqrt56 = std::sqrt(5.0 / 6.0);
  double local[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
  for (const int i : intruder_local_)
    for (const int j : candidates_) {
      if (j == i || (atom->mask[j] & groupbit)) continue;  // contacts within the intruder are not its load
      const double d[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
      const double rsq = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      const double radsum = radius[i] + radius[j];
      if (rsq >= radsum * radsum) continue;
      const double r = std::sqrt(rsq), rinv = 1.0 / r, overlap = radsum - r;
      const double en[3] = {d[0] * rinv, d[1] * rinv, d[2] * rinv};
      const int k = type[i] * (nt + 1) + type[j];
      const double r_eff = radius[i] * radius[j] / radsum;
      const double m_eff = rmass[i] * rmass[j] / (rmass[i] + rmass[j]);
      const double sq = std::sqrt(r_eff * overlap);
      const double kn = 4.0 / 3.0 * y_eff_[k] * sq, sn = 2.0 * y_eff_[k] * sq, st = 8.0 * g_eff_[k] * sq;
      const double gn = -2.0 * sqrt56 * beta_[k] * std::sqrt(sn * m_eff);
      const double gt = -2.0 * sqrt56 * beta_[k] * std::sqrt(st * m_eff);
      const double vr[3] = {v[i][0] - v[j][0], v[i][1] - v[j][1], v[i][2] - v[j][2]};
      const double vn = vr[0] * en[0] + vr[1] * en[1] + vr[2] * en[2];
      const double cri = radius[i] - 0.5 * overlap, crj = radius[j] - 0.5 * overlap;
      double wr[3];
      for (int c = 0; c < 3; c++) wr[c] = (cri * omega[i][c] + crj * omega[j][c]) * rinv;
      const double vtr[3] = {vr[0] - vn * en[0] - (d[2] * wr[1] - d[1] * wr[2]),
                             vr[1] - vn * en[1] - (d[0] * wr[2] - d[2] * wr[0]),
                             vr[2] - vn * en[2] - (d[1] * wr[0] - d[0] * wr[1])};
      const double fn_damp = -gn * vn;
      const double fn = kn * overlap + fn_damp;
      for (int c = 0; c < 3; c++) local[c] += fn_damp * en[c];
      local[3] += gn * vn * vn;
      const double vt2 = vtr[0] * vtr[0] + vtr[1] * vtr[1] + vtr[2] * vtr[2];
      const double *s = stored_shear(i, j);
      const double smag = s ? std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]) : 0.0;
      const double ft_el = st * smag, ft_fric = mu_[k] * std::fabs(fn);
      if (ft_el < ft_fric * (1.0 - 1e-9)) {  // sticking: the dashpot acts
        for (int c = 0; c < 3; c++) local[c] += -gt * vtr[c];
        local[3] += gt * vt2;
      } else {  // sliding: |F_t| = mu |F_n| against the slip; it dissipates mu |F_n| |v_tr|
        local[4] += ft_fric * std::sqrt(vt2);
      }
    }
  double global[5];
  MPI_Allreduce(local, global, 5, MPI_DOUBLE, MPI_SUM, world);
  for (int c = 0; c < 3; c++) f_damp_[c] = global[c];
  *p_visc = global[3];
  *p_fric = global[4];
}

void FixIntruderWork::post_force(int /*vflag*/) {
  if (!readings_) return;
  double pv = 0.0, pf = 0.0;
  measure_damping(&pv, &pf);
  d_visc_.add(pv, update->dt);
  d_fric_.add(pf, update->dt);
}

/* ----------------------------------------------------------------------
   the net contact force on the grains that touch the intruder (every
   contact of theirs, with the intruder, other grains and walls): the total
   force minus gravity (springs act on their own groups only), summed on the
   ranks that own them; collective
------------------------------------------------------------------------- */

void FixIntruderWork::neighbour_force(double fout[3], double *count) {
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **f = atom->f;
  double *radius = atom->radius;
  double *rmass = atom->rmass;
  int *mask = atom->mask;
  // every rank needs the intruder's atoms: gather (x, y, z, r) of the local ones
  std::vector<double> mine;
  for (const int i : intruder_local_) mine.insert(mine.end(), {x[i][0], x[i][1], x[i][2], radius[i]});
  int nmine = static_cast<int>(mine.size());
  std::vector<int> counts(comm->nprocs), offsets(comm->nprocs, 0);
  MPI_Allgather(&nmine, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  for (int p = 1; p < comm->nprocs; p++) offsets[p] = offsets[p - 1] + counts[p - 1];
  std::vector<double> all(offsets.back() + counts.back());
  MPI_Allgatherv(mine.data(), nmine, MPI_DOUBLE, all.data(), counts.data(), offsets.data(),
                 MPI_DOUBLE, world);
  double local[4] = {0.0, 0.0, 0.0, 0.0};
  for (int j = 0; j < nlocal; j++) {
    if (mask[j] & groupbit) continue;
    bool touches = false;
    for (size_t q = 0; q + 3 < all.size() && !touches; q += 4) {
      double dx = x[j][0] - all[q], dy = x[j][1] - all[q + 1], dz = x[j][2] - all[q + 2];
      domain->minimum_image(dx, dy, dz);
      const double reach = radius[j] + all[q + 3];
      touches = dx * dx + dy * dy + dz * dz < reach * reach;
    }
    if (!touches) continue;
    const double mg = (mask[j] & gravity_groupbit_) ? rmass[j] : 0.0;
    double fs[3];
    for (int c = 0; c < 3; c++) local[c] += f[j][c] - mg * gravity_[c];
    for (const FixVirtualSpring *s : springs_) {
      s->force_on(j, fs);
      for (int c = 0; c < 3; c++) local[c] -= fs[c];
    }
    local[3] += 1.0;
  }
  double global[4];
  MPI_Allreduce(local, global, 4, MPI_DOUBLE, MPI_SUM, world);
  for (int c = 0; c < 3; c++) fout[c] = global[c];
  *count = global[3];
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
  if (readings_) {
    double pv = 0.0, pf = 0.0;
    measure_damping(&pv, &pf);
    d_visc_.prime(pv);
    d_fric_.prime(pf);
  }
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
  list[R_D_VISC] = d_visc_.value;
  list[R_D_FRIC] = d_fric_.value;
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
  if (version != kRestartVersion && version != 1.0) {
    char msg[256];
    snprintf(msg, sizeof msg,
             "Compute intruder/work: restart data of an unknown version %g (this package reads "
             "versions 1 and %g): the restart file was written by another version of the package",
             version, kRestartVersion);
    error->all(FLERR, msg);
  }
  double list[R_SIZE];
  for (int i = 0; i < R_SIZE; i++) list[i] = 0.0;
  // version 1 (before the readings' dissipation integrals) ends at R_SIZE_V1
  memcpy(list, buf, (version == 1.0 ? R_SIZE_V1 : R_SIZE) * sizeof(double));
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
  d_visc_.value = list[R_D_VISC];
  d_fric_.value = list[R_D_FRIC];
}
