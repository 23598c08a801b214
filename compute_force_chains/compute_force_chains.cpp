/* ----------------------------------------------------------------------
   compute force/chains

   Contacts: the per-contact forces PairGran stores on each atom (switched on
   here, as compute intruder/work does). A contact is taken once, from the
   grain with the smaller atom id, with the branch vector to the closest
   image of its partner (periodic boundaries), and gathered on rank 0, where
   the walk runs. The pair style stores the contacts only on steps that are
   multiples of `every` (storing them costs ~80 % of a step), and the compute
   evaluates on those steps only. The walk sorts its input, so the chains do not depend on
   the number of ranks. Every call seeds the walk with seed + timestep: the
   draws differ from step to step and repeat exactly in a rerun.
------------------------------------------------------------------------- */

#include "compute_force_chains.h"

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix_contact_property_atom.h"
#include "force.h"
#include "group.h"
#include "pair_gran.h"
#include "update.h"

#include "contact_store.h"
#include "parse.h"

using namespace LAMMPS_NS;
using intruder::quoted;

namespace {

const int kPacked = 8;  // id1 id2 branch[3] force[3]

}  // namespace

ComputeForceChains::ComputeForceChains(LAMMPS *lmp, int &iarg, int narg, char **arg)
    : Compute(lmp, iarg, narg, arg), intruder_group_(-1), every_(1), last_step_(-1),
      pair_(nullptr), contact_forces_(nullptr) {
  const std::string usage =
      "Compute force/chains: usage: compute ID group-ID force/chains intruder GROUP "
      "[strong f] [angle theta] [loops n] [seed S] [every N] [axis x|y|z] [max_loops N]";
  auto fail = [&](const std::string &why) { error->all(FLERR, why.c_str()); };
  intruder::Keywords kw("Compute force/chains", usage,
                        {{"intruder", 1, nullptr}, {"strong", 1, nullptr}, {"angle", 1, nullptr},
                         {"loops", 1, nullptr}, {"seed", 1, nullptr}, {"every", 1, nullptr},
                         {"axis", 1, nullptr}, {"max_loops", 1, nullptr}});
  try {
    kw.parse(narg, arg, iarg);
    iarg = narg;
    const char *name = kw.value("intruder");
    intruder_group_ = group->find(name);
    if (intruder_group_ < 0) kw.fail(std::string("no group ") + quoted(name));
    if (kw.has("strong")) {
      params_.strong_factor = kw.number("strong");
      if (params_.strong_factor < 0.0) kw.bad_value("strong", ">= 0");
    }
    if (kw.has("angle")) {
      params_.theta_deg = kw.number("angle");
      if (!(params_.theta_deg > 0.0 && params_.theta_deg <= 180.0))
        kw.bad_value("angle", "in (0, 180] degrees");
    }
    if (kw.has("loops")) {
      params_.loop_factor = kw.number("loops");
      if (params_.loop_factor < 1.0) kw.bad_value("loops", ">= 1");
    }
    if (kw.has("seed")) {
      const int64_t s = kw.integer("seed");
      if (s <= 0) kw.bad_value("seed", "> 0");
      params_.seed = static_cast<uint64_t>(s);
    }
    if (kw.has("every")) {
      every_ = kw.integer("every");
      if (every_ < 1) kw.bad_value("every", ">= 1");
    }
    if (kw.has("max_loops")) {
      params_.max_loops = kw.integer("max_loops");
      if (params_.max_loops < 0) kw.bad_value("max_loops", ">= 0");
    }
    if (kw.has("axis")) params_.axis = kw.axis("axis");
  } catch (const intruder::ParseError &e) {
    fail(e.what());
  }
  if (group->count(intruder_group_) != 1)
    fail(std::string("Compute force/chains: the intruder group ") +
         quoted(group->names[intruder_group_]) + " must hold exactly one atom");
  if (!atom->tag_enable) fail("Compute force/chains requires atom IDs");

  pair_ = dynamic_cast<PairGran *>(force->pair_match("gran", 0));
  if (!pair_) fail("Compute force/chains requires pair_style gran to be defined before it");
  // the pair style keeps every contact's force only on the steps evaluated
  // (storing them costs ~80 % of a step)
  if (pair_->storeContactForces() && pair_->storeContactForcesEvery() != every_)
    fail("Compute force/chains: contact forces are already stored every " +
         std::to_string(pair_->storeContactForcesEvery()) + " steps by another compute; use that every");
  pair_->do_store_contact_forces_every(static_cast<int>(every_));

  vector_flag = 1;
  size_vector = kSizeVector;
  extvector = 0;
  vector = new double[kSizeVector];
  for (int i = 0; i < kSizeVector; i++) vector[i] = 0.0;
  local_flag = 1;
  size_local_cols = kLocalColumns;
  size_local_rows = 0;
  array_local = nullptr;
}

ComputeForceChains::~ComputeForceChains() { delete[] vector; }

void ComputeForceChains::init() {
  contact_forces_ = pair_->fix_contact_forces();
  if (!contact_forces_) error->all(FLERR, "Compute force/chains: pair gran does not store contact forces");
}

/* ----------------------------------------------------------------------
   every contact of the group once, on rank 0 (other ranks: empty)
------------------------------------------------------------------------- */

void ComputeForceChains::gather_contacts() {
  tagint *tag = atom->tag;
  int *mask = atom->mask;
  double **x = atom->x;

  std::vector<double> &mine = mine_;
  mine.clear();
  intruder::for_each_contact_once(lmp, contact_forces_, [&](int i, int j, const double *f_on_i) {
    if (!(mask[i] & groupbit) || !(mask[j] & groupbit)) return;
    const double packed[kPacked] = {static_cast<double>(tag[i]), static_cast<double>(tag[j]),
                                    x[j][0] - x[i][0], x[j][1] - x[i][1], x[j][2] - x[i][2],
                                    -f_on_i[0], -f_on_i[1], -f_on_i[2]};
    mine.insert(mine.end(), packed, packed + kPacked);
  });

  int n_mine = static_cast<int>(mine.size());
  std::vector<int> &counts = counts_, &offsets = offsets_;
  counts.assign(comm->nprocs, 0);
  offsets.assign(comm->nprocs, 0);
  MPI_Gather(&n_mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
  std::vector<double> &packed = packed_;
  packed.clear();
  if (comm->me == 0) {
    for (int r = 1; r < comm->nprocs; r++) offsets[r] = offsets[r - 1] + counts[r - 1];
    packed.resize(offsets.back() + counts.back());
  }
  MPI_Gatherv(mine.data(), n_mine, MPI_DOUBLE, packed.data(), counts.data(), offsets.data(),
              MPI_DOUBLE, 0, world);

  std::vector<intruder::Contact> &all = contacts_;
  all.clear();
  if (comm->me != 0) return;
  all.resize(packed.size() / kPacked);
  for (size_t c = 0; c < all.size(); c++) {
    const double *q = &packed[c * kPacked];
    all[c].id1 = static_cast<int64_t>(q[0]);
    all[c].id2 = static_cast<int64_t>(q[1]);
    for (int d = 0; d < 3; d++) {
      all[c].branch[d] = q[2 + d];
      all[c].force[d] = q[5 + d];
    }
  }
}

/* ---------------------------------------------------------------------- */

void ComputeForceChains::evaluate() {
  // the contact forces exist only on multiples of every: elsewhere the results
  // of the last evaluation stand (zeros before the first)
  if (update->ntimestep == last_step_ || update->ntimestep % every_ != 0) return;
  last_step_ = update->ntimestep;

  // the intruder's atom id, known on every rank
  tagint mine = 0;
  for (int i = 0; i < atom->nlocal; i++)
    if (atom->mask[i] & group->bitmask[intruder_group_]) mine = atom->tag[i];
  tagint intruder_id = 0;
  MPI_Allreduce(&mine, &intruder_id, 1, MPI_LMP_TAGINT, MPI_MAX, world);

  gather_contacts();

  double result[kSizeVector] = {0};
  rows_.clear();
  if (comm->me == 0) {
    intruder::ForceChainParams p = params_;
    p.intruder_id = intruder_id;
    p.seed = params_.seed + static_cast<uint64_t>(update->ntimestep);
    intruder::ForceChainResult r;
    try {
      r = intruder::find_force_chains(contacts_.data(), contacts_.size(), p, workspace_);
    } catch (const std::invalid_argument &e) {
      error->one(FLERR, (std::string("Compute force/chains: ") + e.what()).c_str());
    }
    result[0] = static_cast<double>(r.n_unique);
    result[1] = static_cast<double>(r.n_short);
    result[2] = static_cast<double>(r.n_long);
    result[3] = r.mean_length;
    result[4] = r.f_sf_per_chain;
    result[5] = r.f_sf_union;
    result[6] = static_cast<double>(r.n_under);
    result[7] = static_cast<double>(r.loops);
    result[8] = static_cast<double>(r.n_strong);
    result[9] = r.strong_threshold;
    for (size_t c = 0; c < r.chains.size(); c++) {
      const intruder::ForceChain &chain = r.chains[c];
      for (size_t s = 0; s < chain.size(); s++) {
        const auto &f = chain.force[s];
        const double row[kLocalColumns] = {
            static_cast<double>(c + 1), static_cast<double>(chain.ids[s]),
            static_cast<double>(chain.ids[s + 1]),
            std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]), f[params_.axis]};
        rows_.insert(rows_.end(), row, row + kLocalColumns);
      }
    }
  }
  MPI_Bcast(result, kSizeVector, MPI_DOUBLE, 0, world);
  for (int i = 0; i < kSizeVector; i++) vector[i] = result[i];

  size_local_rows = static_cast<int>(rows_.size() / kLocalColumns);
  row_ptrs_.resize(size_local_rows);
  for (int r = 0; r < size_local_rows; r++) row_ptrs_[r] = &rows_[r * kLocalColumns];
  array_local = size_local_rows ? row_ptrs_.data() : nullptr;
}

void ComputeForceChains::compute_vector() {
  invoked_vector = update->ntimestep;
  evaluate();
}

void ComputeForceChains::compute_local() {
  invoked_local = update->ntimestep;
  evaluate();
}

double ComputeForceChains::memory_usage() {
  return static_cast<double>(rows_.capacity() * sizeof(double) + row_ptrs_.capacity() * sizeof(double *) +
                             (mine_.capacity() + packed_.capacity()) * sizeof(double) +
                             contacts_.capacity() * sizeof(intruder::Contact) + workspace_.bytes());
}
