// fix contact/tap and its ContactTap: see contact_tap.h.
#include "contact_tap.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "modify.h"
#include "neigh_list.h"
#include "pair_gran.h"
#include "update.h"

namespace intruder {

namespace {
// the arguments of a compute pair/gran/local that keeps nothing itself
char kId[] = "intruder_contact_tap", kGroup[] = "all", kStyle[] = "pair/gran/local", kForce[] = "force";
char *kArgs[] = {kId, kGroup, kStyle, kForce};
}  // namespace

ContactTap::ContactTap(LAMMPS_NS::LAMMPS *lmp, int &first) : ComputePairGranLocal(lmp, first, 4, kArgs) {}

ContactTap::~ContactTap() {
  // a pair style deleted first has cleared reference_exists (reference_deleted())
  if (reference_exists && pairgran) pairgran->unregister_compute_pair_local(this);
}

namespace {
// PairGran::compute_force(eflag, vflag, addflag) and the two flags
// PairGran::compute() sets before calling it are protected; pointers to them
// named through a derived class are what C++ allows ([class.protected]). The
// class is never instantiated.
struct PairGranAccess : LAMMPS_NS::PairGran {
  using Evaluate = void (LAMMPS_NS::PairGran::*)(int, int, int);
  static Evaluate evaluate() { return &PairGranAccess::compute_force; }
  static int LAMMPS_NS::PairGran::*computeflag() { return &PairGranAccess::computeflag_; }
  static int LAMMPS_NS::PairGran::*shearupdate() { return &PairGranAccess::shearupdate_; }
};
}  // namespace

void ContactTap::save_state() {
  LAMMPS_NS::NeighList *list = pairgran->list, *hist = pairgran->listgranhistory;
  hist_.clear();
  flags_.clear();
  if (hist) {
    const int dnum = pairgran->dnum();  // the stride the pair loop uses
    for (int ii = 0; ii < list->inum; ii++) {
      const int i = list->ilist[ii], n = list->numneigh[i];
      hist_.insert(hist_.end(), hist->firstdouble[i], hist->firstdouble[i] + n * dnum);
      flags_.insert(flags_.end(), hist->firstneigh[i], hist->firstneigh[i] + n);
    }
  }
  const int nall = atom->nlocal + atom->nghost;
  ft_.resize(6 * static_cast<size_t>(nall));
  for (int i = 0; i < nall; i++) {
    std::copy(atom->f[i], atom->f[i] + 3, ft_.data() + 6 * i);
    std::copy(atom->torque[i], atom->torque[i] + 3, ft_.data() + 6 * i + 3);
  }
}

void ContactTap::restore_state() {
  LAMMPS_NS::NeighList *list = pairgran->list, *hist = pairgran->listgranhistory;
  if (hist) {
    const int dnum = pairgran->dnum();  // the stride the pair loop uses
    size_t k = 0;
    for (int ii = 0; ii < list->inum; ii++) {
      const int i = list->ilist[ii], n = list->numneigh[i];
      std::copy(hist_.data() + k * dnum, hist_.data() + (k + n) * dnum, hist->firstdouble[i]);
      std::copy(flags_.data() + k, flags_.data() + k + n, hist->firstneigh[i]);
      k += static_cast<size_t>(n);
    }
  }
  const int nall = atom->nlocal + atom->nghost;
  for (int i = 0; i < nall; i++) {
    std::copy(ft_.data() + 6 * i, ft_.data() + 6 * i + 3, atom->f[i]);
    std::copy(ft_.data() + 6 * i + 3, ft_.data() + 6 * i + 6, atom->torque[i]);
  }
}

void ContactTap::collect(int groupbit, std::vector<TapContact> *out) {
  if (!reference_exists || !pairgran)
    error->all(FLERR, "fix contact/tap: the granular pair style it was registered with no longer exists");
  out->clear();
  out_ = out;
  groupbit_ = groupbit;
  save_state();
  // the flags PairGran::compute() sets before its evaluation
  pairgran->*PairGranAccess::computeflag() = 1;
  pairgran->*PairGranAccess::shearupdate() = update->setupflag ? 0 : 1;
  (pairgran->*PairGranAccess::evaluate())(0, 0, 1);  // no energy or virial tallied
  restore_state();
  out_ = nullptr;
}

void ContactTap::add_pair(int i, int j, double fx, double fy, double fz, double, double, double, double *,
                          const double *const) {
  if (!out_) return;  // an evaluation not asked for by collect() (none is made)
  const int *mask = atom->mask;
  if (!(mask[i] & groupbit_) || !(mask[j] & groupbit_)) return;
  const LAMMPS_NS::tagint *tag = atom->tag;
  if (j >= atom->nlocal) {
    if (tag[i] > tag[j]) return;  // the owner of the smaller id takes it
    out_->push_back({i, j, {fx, fy, fz}});
  } else if (tag[i] < tag[j]) {
    out_->push_back({i, j, {fx, fy, fz}});
  } else {
    out_->push_back({j, i, {-fx, -fy, -fz}});  // listed once: given from the smaller id's side
  }
}

}  // namespace intruder

using namespace LAMMPS_NS;

FixContactTap::FixContactTap(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), every_(1), collected_step_(-1) {
  if (narg != 5) error->all(FLERR, "fix contact/tap (internal): usage: fix ID group contact/tap EVERY OWNER");
  const std::string owner = arg[4];
  every_ = std::atoll(arg[3]);
  if (every_ < 1) error->all(FLERR, (owner + ": the contact tap's every must be >= 1").c_str());
  auto *pair = dynamic_cast<PairGran *>(force->pair_match("gran", 0));
  if (!pair) error->all(FLERR, (owner + " requires a granular pair style defined before it").c_str());
  if (modify->n_fixes_style("rigid") > 0)  // PairGran::compute() updates the rigid masses first
    error->all(FLERR, (owner + ": contacts recompute does not support fix rigid (use contacts store)").c_str());
  if (dynamic_cast<intruder::ContactTap *>(pair->cpl()))
    error->all(FLERR, (owner + ": another compute force/chains with contacts recompute holds the granular "
                               "pair style's one compute pair/gran/local slot; give this one contacts store")
                          .c_str());
  if (pair->cpl())
    error->all(FLERR, (owner + ": the granular pair style serves one compute pair/gran/local and another "
                               "one holds it; remove that compute").c_str());
  // LIGGGHTS' compute pair/gran/local refuses to be created after the first
  // run (update->ntimestep > 0): its own occasional neighbour list and its
  // array are set up before it. The tap has neither (it reads the pair
  // style's list inside the pair's own evaluation and keeps no array), so it
  // is made with the step counter at 0, restored at once: a deck can define
  // it after read_restart, as the drag decks do.
  const bigint step = update->ntimestep;
  update->ntimestep = 0;
  int first = 3;
  tap_.reset(new intruder::ContactTap(lmp, first));
  update->ntimestep = step;
  tap_->init();  // registers with the pair style (what post_create() does for a compute made by Modify)
}

FixContactTap::~FixContactTap() {
  // the cost of the dry runs (rank 0's share), for the log
  if (comm->me == 0 && dry_runs_ > 0) {
    char line[300];
    snprintf(line, sizeof line,
             "fix contact/tap %s: %lld dry runs of the pair evaluation on %d rank(s); rank 0: %.4f s "
             "(%.3f ms each)\n",
             id, static_cast<long long>(dry_runs_), comm->nprocs, dry_run_s_,
             1e3 * dry_run_s_ / static_cast<double>(dry_runs_));
    if (screen) fputs(line, screen);
    if (logfile) fputs(line, logfile);
  }
}

int FixContactTap::setmask() { return FixConst::PRE_FORCE; }

void FixContactTap::init() { tap_->init(); }  // a redefined pair style: register with the new one

void FixContactTap::setup_pre_force(int vflag) { pre_force(vflag); }

void FixContactTap::pre_force(int) {
  if (update->ntimestep % every_ != 0) return;
  const double t0 = MPI_Wtime();
  tap_->collect(groupbit, &contacts_);
  dry_run_s_ += MPI_Wtime() - t0;
  dry_runs_++;
  collected_step_ = update->ntimestep;
}

const std::vector<intruder::TapContact> &FixContactTap::contacts(bigint step) {
  if (step != collected_step_)
    error->all(FLERR, ("fix contact/tap: the contacts of step " + std::to_string(step) +
                       " were not collected (a compute evaluated outside a run, or on a step that is not a "
                       "multiple of its every)").c_str());
  return contacts_;
}

double FixContactTap::memory_usage() {
  return static_cast<double>(contacts_.capacity() * sizeof(intruder::TapContact));
}
