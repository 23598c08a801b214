/* ----------------------------------------------------------------------
   compute force/chains

   Contacts (`contacts`): `recompute` (the default) runs the step's own pair
   evaluation once more, as a dry run just before it, through the internal
   fix contact/tap (contact_tap.h: one pair loop, nothing on the other
   steps); `store` reads the per-contact forces PairGran stores on each atom
   (contact_store.h; dearer at 2 ranks: it communicates the partner lists).
   Both give the step's forces, bit for bit. A contact is taken once, from
   the grain with the smaller atom id, with the branch vector to the image of
   its partner the pair style used (the closest one), on the rank that owns
   that grain. The compute evaluates on multiples of `every` only.

   An evaluation, on every rank at once:
     1. the rank's own contacts, the exact sum of their |F| (ExactSum) and
        their count; one MPI_Allreduce of both gives the mean and the strong
        threshold, bit for bit the same on every rank and for any number of
        ranks;
     2. the rank indexes its strong contacts by grain;
     3. rounds of StrongFrontier: the grains a walk can enter whose strong
        contacts are not known yet (the intruder first) are looked up by
        every rank, and the strong contacts found are shared with all;
        until no new grain is reachable (a walk turns by <= 45 degrees at
        every grain, so few contacts qualify). Each rank also looks ahead
        within its own contacts (intruder::look_ahead()): from what all ranks know
        and its own strong contacts of the requested grains, it follows the
        walk's states as far as its own contacts reach and shares those
        contacts in the same round. Every grain it so reaches is one a walk
        can enter (each state is a real strong contact that passes the
        angle test), so it shares nothing a round would not have asked for
        later; a chain of levels inside one subdomain then costs one round,
        not one per level. One MPI_Allgather of a fixed-size block per rank
        and round, and one MPI_Allgatherv of the rest when a rank has more
        than kRoundBlock contacts to share (each collective counts as a
        round);
     4. every rank walks those contacts (find_force_chains_strong()), the
        same input on every rank, so no broadcast is needed.
   Only the strong contacts near the intruder travel, not every contact of
   the bed to rank 0. The walk sorts its input, so the chains do not depend on
   the number of ranks: the same chains as find_force_chains() on every
   contact (`verify yes` checks that at every evaluation). Every call seeds
   the walk with seed + timestep: the draws differ from step to step and
   repeat exactly in a rerun.
------------------------------------------------------------------------- */

#include "compute_force_chains.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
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
#include "contact_tap.h"
#include "modify.h"
#include "parse.h"

using namespace LAMMPS_NS;
using intruder::quoted;

using intruder::Contact;

ComputeForceChains::ComputeForceChains(LAMMPS *lmp, int &iarg, int narg, char **arg)
    : Compute(lmp, iarg, narg, arg), intruder_group_(-1), every_(1), last_step_(-1),
      verify_(false), intruder_id_(0), pair_(nullptr), contact_forces_(nullptr), evaluations_(0),
      rounds_(0), rounds_sum_(0), gathered_(0), t_local_(0), t_rounds_(0), t_walk_(0) {
  const std::string usage =
      "Compute force/chains: usage: compute ID group-ID force/chains intruder GROUP "
      "[strong f] [angle theta] [loops n] [seed S] [every N] [axis x|y|z] [max_loops N] [verify yes|no] "
      "[contacts recompute|store]";
  auto fail = [&](const std::string &why) { error->all(FLERR, why.c_str()); };
  bool use_store = false;  // contacts store (else recompute, through the internal fix tap_)
  intruder::Keywords kw("Compute force/chains", usage,
                        {{"intruder", 1, nullptr}, {"strong", 1, nullptr}, {"angle", 1, nullptr},
                         {"loops", 1, nullptr}, {"seed", 1, nullptr}, {"every", 1, nullptr},
                         {"axis", 1, nullptr}, {"max_loops", 1, nullptr}, {"verify", 1, nullptr},
                         {"contacts", 1, nullptr}});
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
    if (kw.has("verify")) verify_ = kw.yes_no("verify");
    if (kw.has("contacts")) use_store = kw.choice("contacts", {"recompute", "store"}) == 1;
  } catch (const intruder::ParseError &e) {
    fail(e.what());
  }
  if (group->count(intruder_group_) != 1)
    fail(std::string("Compute force/chains: the intruder group ") +
         quoted(group->names[intruder_group_]) + " must hold exactly one atom");
  if (!atom->tag_enable) fail("Compute force/chains requires atom IDs");

  pair_ = dynamic_cast<PairGran *>(force->pair_match("gran", 0));
  if (!pair_) fail("Compute force/chains requires pair_style gran to be defined before it");
  if (use_store) {
    // the pair style keeps every contact's force only on the steps evaluated
    if (pair_->storeContactForces() && pair_->storeContactForcesEvery() != every_)
      fail("Compute force/chains: contact forces are already stored every " +
           std::to_string(pair_->storeContactForcesEvery()) + " steps by another compute; use that every");
    pair_->do_store_contact_forces_every(static_cast<int>(every_));
  } else {
    // the internal fix that collects the contacts in pre_force (contact_tap.h)
    const std::string tap_id = std::string(id) + "_tap";
    id_tap_ = new char[tap_id.size() + 1];
    strcpy(id_tap_, tap_id.c_str());
    if (modify->find_fix_id(id_tap_) == nullptr) {
      const std::string every = std::to_string(every_);
      const char *fixarg[5] = {id_tap_, group->names[igroup], "contact/tap", every.c_str(),
                               "Compute force/chains (contacts recompute)"};
      modify->add_fix(5, const_cast<char **>(fixarg));
    }
    tap_ = dynamic_cast<FixContactTap *>(modify->find_fix_id(id_tap_));
    if (!tap_) fail("Compute force/chains: could not create its internal fix " + tap_id);
  }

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

ComputeForceChains::~ComputeForceChains() {
  // the cost of the evaluations (rank 0's share), for the log
  if (comm->me == 0 && evaluations_ > 0) {
    char line[400];
    snprintf(line, sizeof line,
             "compute force/chains %s: %lld evaluations on %d rank(s); rank 0: local pass %.4f s, "
             "reduction and rounds %.4f s, walk %.4f s (%.3f ms per evaluation); last: %g rounds, "
             "%g contacts walked; %.3f rounds per evaluation (mean)\n",
             id, static_cast<long long>(evaluations_), comm->nprocs, t_local_, t_rounds_, t_walk_,
             1e3 * (t_local_ + t_rounds_ + t_walk_) / static_cast<double>(evaluations_), rounds_, gathered_,
             rounds_sum_ / static_cast<double>(evaluations_));
    if (screen) fputs(line, screen);
    if (logfile) fputs(line, logfile);
  }
  // the fixes may already be gone when LIGGGHTS shuts down
  if (modify->nfix && id_tap_ && modify->find_fix_id(id_tap_)) modify->delete_fix(id_tap_);
  delete[] id_tap_;
  delete[] vector;
}

void ComputeForceChains::init() {
  if (!tap_) {
    contact_forces_ = pair_->fix_contact_forces();
    if (!contact_forces_) error->all(FLERR, "Compute force/chains: pair gran does not store contact forces");
  }
  // the intruder's atom id, known on every rank
  tagint mine = 0;
  for (int i = 0; i < atom->nlocal; i++)
    if (atom->mask[i] & group->bitmask[intruder_group_]) mine = atom->tag[i];
  MPI_Allreduce(&mine, &intruder_id_, 1, MPI_LMP_TAGINT, MPI_MAX, world);
}

/* ---------------------------------------------------------------------- */

void ComputeForceChains::evaluate() {
  // evaluated on multiples of every only (the contacts are collected or
  // stored only there): elsewhere the results of the last evaluation stand
  // (zeros before the first)
  if (update->ntimestep == last_step_ || update->ntimestep % every_ != 0) return;
  last_step_ = update->ntimestep;
  if (intruder_id_ <= 0) error->all(FLERR, "Compute force/chains: the intruder atom was not found");
  double t0 = MPI_Wtime();

  // 1. this rank's contacts of the group, the exact sum of |F| and the count
  tagint *tag = atom->tag;
  int *mask = atom->mask;
  double **x = atom->x;
  owned_.clear();
  intruder::ExactSum sum;
  int64_t bad = 0;
  Contact first_bad;
  auto take = [&](int i, int j, const double *f_on_i) {
    if (!(mask[i] & groupbit) || !(mask[j] & groupbit)) return;
    Contact c;
    c.id1 = tag[i];
    c.id2 = tag[j];
    bool finite = true;
    for (int d = 0; d < 3; d++) {
      c.branch[d] = x[j][d] - x[i][d];
      c.force[d] = -f_on_i[d];
      finite = finite && std::isfinite(c.branch[d]) && std::isfinite(c.force[d]);
    }
    const double f = intruder::force_magnitude(c);
    if (!finite || !std::isfinite(f)) {
      if (bad++ == 0) first_bad = c;
      return;
    }
    sum.add(f);
    owned_.push_back(c);
  };
  if (tap_) {
    for (const intruder::TapContact &c : tap_->contacts(update->ntimestep)) take(c.i, c.j, c.f_on_i);
  } else {
    intruder::for_each_contact_once(lmp, contact_forces_, take);
  }
  sum.normalize();
  const int kRed = intruder::ExactSum::kLimbs + 2;
  int64_t red[kRed], all[kRed];
  for (int k = 0; k < intruder::ExactSum::kLimbs; k++) red[k] = sum.limb[k];
  red[kRed - 2] = static_cast<int64_t>(owned_.size());
  red[kRed - 1] = bad;
  const double t1 = MPI_Wtime();
  MPI_Allreduce(red, all, kRed, MPI_INT64_T, MPI_SUM, world);
  const double t2 = MPI_Wtime();
  if (all[kRed - 1] > 0) {
    std::string msg = "Compute force/chains: " + std::to_string(all[kRed - 1]) +
                      " contact(s) with a non-finite force or position";
    if (bad > 0)
      msg += " (one joins atoms " + std::to_string(first_bad.id1) + " and " + std::to_string(first_bad.id2) + ")";
    error->all(FLERR, msg.c_str());
  }
  for (int k = 0; k < intruder::ExactSum::kLimbs; k++) sum.limb[k] = all[k];
  const int64_t n_contacts = all[kRed - 2];
  const double mean = n_contacts > 0 ? sum.value() / static_cast<double>(n_contacts) : 0.0;
  const double threshold = params_.strong_factor * mean;

  // 2. the strong ones, indexed by the grains' local/ghost index (atom->map)
  const int nall = atom->nlocal + atom->nghost;
  strong_.clear();
  for (size_t k = 0; k < owned_.size(); k++)
    if (intruder::force_magnitude(owned_[k]) > threshold) strong_.push_back(static_cast<int>(k));
  const int ns = static_cast<int>(strong_.size());
  at_start_.assign(nall + 1, 0);
  for (int s = 0; s < ns; s++) {
    const Contact &c = owned_[strong_[s]];
    at_start_[atom->map(static_cast<int>(c.id1))]++;
    at_start_[atom->map(static_cast<int>(c.id2))]++;
  }
  for (int v = 0; v < nall; v++) at_start_[v + 1] += at_start_[v];  // end of v's range
  at_.resize(2 * static_cast<size_t>(ns));
  for (int s = ns - 1; s >= 0; s--) {
    const Contact &c = owned_[strong_[s]];
    at_[--at_start_[atom->map(static_cast<int>(c.id1))]] = s;
    at_[--at_start_[atom->map(static_cast<int>(c.id2))]] = s;
  }  // now at_start_[v] is the start of v's range
  sent_.assign(ns, 0);
  const double t3 = MPI_Wtime();

  // 3. rounds: share the strong contacts of the grains a walk can reach
  frontier_.reset(intruder_id_, params_.theta_deg);
  expanded_.clear();
  int64_t n_strong = ns;
  int round = 0;
  const int nprocs = comm->nprocs;
  for (;;) {
    request_ = frontier_.next();
    if (request_.empty()) break;
    send_.clear();
    for (const int64_t id : request_) share_own(id);
    try {
      intruder::look_ahead(ahead_, frontier_, intruder_id_, params_.theta_deg, expanded_, request_, send_,
                           [this](int64_t id) { share_own(id); });
      if (nprocs == 1) {
        round++;
        for (const Contact &c : send_) frontier_.add(c);
      } else {
        // one MPI_Allgather of a fixed-size block per rank: a header (id1 = contacts in
        // the block, id2 = contacts still to come, branch[0] = the rank's strong count
        // in round 0) and up to kRoundBlock contacts; when any rank has more, one
        // MPI_Allgatherv of every rank's rest, sized by the headers: a round is one or two
        // collectives however many contacts the look ahead found
        const size_t per = kRoundBlock + 1;
        block_.resize(per);
        recv_.resize(per * nprocs);
        const bool first = round == 0;
        if (first) n_strong = 0;
        const size_t n = std::min(static_cast<size_t>(kRoundBlock), send_.size());
        block_[0] = Contact();
        block_[0].id1 = static_cast<int64_t>(n);
        block_[0].id2 = static_cast<int64_t>(send_.size() - n);
        block_[0].branch[0] = first ? static_cast<double>(ns) : 0.0;
        std::copy(send_.begin(), send_.begin() + n, block_.begin() + 1);
        MPI_Allgather(block_.data(), static_cast<int>(per * sizeof(Contact)), MPI_BYTE, recv_.data(),
                      static_cast<int>(per * sizeof(Contact)), MPI_BYTE, world);
        round++;
        counts_.assign(nprocs, 0);
        displs_.assign(nprocs, 0);
        int64_t rest = 0;
        for (int r = 0; r < nprocs; r++) {
          const Contact &head = recv_[r * per];
          for (int64_t k = 0; k < head.id1; k++) frontier_.add(recv_[r * per + 1 + k]);
          n_strong += static_cast<int64_t>(head.branch[0]);
          if (rest + head.id2 > static_cast<int64_t>(INT_MAX / sizeof(Contact)))
            error->all(FLERR, "Compute force/chains: too many contacts to share in one round");
          counts_[r] = static_cast<int>(head.id2 * static_cast<int64_t>(sizeof(Contact)));
          displs_[r] = static_cast<int>(rest * static_cast<int64_t>(sizeof(Contact)));
          rest += head.id2;
        }
        if (rest > 0) {
          rest_.resize(rest);
          MPI_Allgatherv(send_.data() + n, static_cast<int>((send_.size() - n) * sizeof(Contact)), MPI_BYTE,
                         rest_.data(), counts_.data(), displs_.data(), MPI_BYTE, world);
          round++;
          for (const Contact &c : rest_) frontier_.add(c);
        }
      }
    } catch (const std::invalid_argument &e) {
      error->all(FLERR, (std::string("Compute force/chains: ") + e.what()).c_str());
    }
    for (const int64_t id : request_) {
      frontier_.expanded(id);
      expanded_.push_back(id);
    }
  }
  const double t4 = MPI_Wtime();

  // 4. the walk, the same on every rank
  intruder::ForceChainParams p = params_;
  p.intruder_id = intruder_id_;
  p.seed = params_.seed + static_cast<uint64_t>(update->ntimestep);
  const std::vector<Contact> &reach = frontier_.contacts();
  intruder::ForceChainResult r;
  try {
    r = intruder::find_force_chains_strong(reach.data(), reach.size(), p, mean,
                                           static_cast<size_t>(n_strong), workspace_);
  } catch (const std::invalid_argument &e) {
    error->all(FLERR, (std::string("Compute force/chains: ") + e.what()).c_str());
  }
  const double t5 = MPI_Wtime();
  evaluations_++;
  rounds_ = round;
  rounds_sum_ += round;
  gathered_ = static_cast<double>(reach.size());
  t_local_ += (t1 - t0) + (t3 - t2);
  t_rounds_ += (t2 - t1) + (t4 - t3);
  t_walk_ += t5 - t4;

  vector[0] = static_cast<double>(r.n_unique);
  vector[1] = static_cast<double>(r.n_short);
  vector[2] = static_cast<double>(r.n_long);
  vector[3] = r.mean_length;
  vector[4] = r.f_sf_per_chain;
  vector[5] = r.f_sf_union;
  vector[6] = static_cast<double>(r.n_under);
  vector[7] = static_cast<double>(r.loops);
  vector[8] = static_cast<double>(r.n_strong);
  vector[9] = r.strong_threshold;
  vector[10] = rounds_;
  vector[11] = gathered_;
  vector[12] = static_cast<double>(evaluations_);
  vector[13] = t_local_;
  vector[14] = t_rounds_;
  vector[15] = t_walk_;

  rows_.clear();
  if (comm->me == 0)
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
  size_local_rows = static_cast<int>(rows_.size() / kLocalColumns);
  row_ptrs_.resize(size_local_rows);
  for (int k = 0; k < size_local_rows; k++) row_ptrs_[k] = &rows_[k * kLocalColumns];
  array_local = size_local_rows ? row_ptrs_.data() : nullptr;

  if (verify_) verify(r, p);
}

/* ----------------------------------------------------------------------
   this rank's strong contacts at grain `id` (a local or ghost atom here) that
   it has not shared yet, into send_
------------------------------------------------------------------------- */

void ComputeForceChains::share_own(int64_t id) {
  if (id < 1 || id > atom->map_tag_max) return;
  const int m = atom->map(static_cast<int>(id));
  if (m < 0 || m >= atom->nlocal + atom->nghost) return;
  for (int e = at_start_[m]; e < at_start_[m + 1]; e++)
    if (!sent_[at_[e]]) {
      sent_[at_[e]] = 1;
      send_.push_back(owned_[strong_[at_[e]]]);
    }
}

/* ----------------------------------------------------------------------
   verify yes: every contact gathered on rank 0 and walked there, the serial
   reference (find_force_chains() on the whole network); any difference from
   the distributed result stops the run
------------------------------------------------------------------------- */

void ComputeForceChains::verify(const intruder::ForceChainResult &r, const intruder::ForceChainParams &p) {
  const int nprocs = comm->nprocs;
  int mine = static_cast<int>(owned_.size() * sizeof(Contact));
  std::vector<int> counts(nprocs, 0), offsets(nprocs, 0);
  MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
  std::vector<Contact> every;
  if (comm->me == 0) {
    for (int k = 1; k < nprocs; k++) offsets[k] = offsets[k - 1] + counts[k - 1];
    every.resize((offsets.back() + counts.back()) / sizeof(Contact));
  }
  MPI_Gatherv(owned_.data(), mine, MPI_BYTE, every.data(), counts.data(), offsets.data(), MPI_BYTE, 0,
              world);
  char what[512] = "";
  if (comm->me == 0) {
    intruder::ForceChainResult s;
    try {
      s = intruder::find_force_chains(every.data(), every.size(), p);
    } catch (const std::invalid_argument &e) {
      snprintf(what, sizeof what, "the serial walk rejects the contacts: %s", e.what());
    }
    auto differ = [&](const char *name, double a, double b) {
      if (what[0] == 0 && !(a == b))
        snprintf(what, sizeof what, "%s is %.17g, the serial walk gives %.17g", name, a, b);
    };
    if (what[0] == 0) {
      differ("the number of chains", r.n_unique, s.n_unique);
      differ("the number of short chains", r.n_short, s.n_short);
      differ("the number of long chains", r.n_long, s.n_long);
      differ("the number of 1-2 contact chains", r.n_under, s.n_under);
      differ("the number of walks", r.loops, s.loops);
      differ("the number of strong contacts", r.n_strong, s.n_strong);
      differ("the strong threshold", r.strong_threshold, s.strong_threshold);
      differ("the mean chain length", r.mean_length, s.mean_length);
      differ("F_SF (Eq. 5)", r.f_sf_per_chain, s.f_sf_per_chain);
      differ("F_SF (distinct contacts)", r.f_sf_union, s.f_sf_union);
      for (size_t c = 0; what[0] == 0 && c < r.chains.size() && c < s.chains.size(); c++) {
        if (r.chains[c].ids != s.chains[c].ids)
          snprintf(what, sizeof what, "chain %zu has other grains than in the serial walk", c + 1);
        for (size_t k = 0; what[0] == 0 && k < r.chains[c].size(); k++)
          for (int d = 0; d < 3; d++) differ("a chain force component", r.chains[c].force[k][d], s.chains[c].force[k][d]);
      }
    }
  }
  MPI_Bcast(what, sizeof what, MPI_CHAR, 0, world);
  if (what[0] != 0)
    error->all(FLERR, (std::string("Compute force/chains: verify: step ") +
                       std::to_string(update->ntimestep) + ": " + what).c_str());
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
  auto cap = [](const auto &v) { return static_cast<double>(v.capacity() * sizeof(v[0])); };
  return cap(rows_) + cap(row_ptrs_) + cap(owned_) + cap(strong_) + cap(at_start_) + cap(at_) +
         cap(sent_) + cap(send_) + cap(recv_) + cap(block_) + cap(rest_) + cap(counts_) + cap(displs_) +
         cap(request_) + cap(expanded_) +
         static_cast<double>(frontier_.bytes() + ahead_.bytes() + workspace_.bytes());
}
