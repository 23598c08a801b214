/* ----------------------------------------------------------------------
   fix contact/tap: internal fix that hands a compute every grain-grain
   contact of a step once, from one extra evaluation of the pair style.
   Created by compute force/chains (contacts recompute); not meant to be used
   directly.

   LIGGGHTS' other way to the per-contact forces, the per-contact store
   (PairGran::do_store_contact_forces, read by contact_store.h), keeps a
   partner list per atom in a fix contactproperty/atom: on each stored step
   has_partner/add_partner for both atoms of every contact inside the pair
   loop and a forward communication of the lists, and the fix's per-atom
   arrays travel with the atoms on every step. With chains every sample on
   the 27 545-grain parametric bed that made the drag +8 % slower at 1 rank
   and +16 % at 2 ranks, where the list communication grows (Comm 19 % of
   the loop, median, against 4.5 %); this fix: +5 % (docs/performance.md).

   This fix instead runs the step's own force evaluation one more time, as a
   dry run, on the steps it is needed: in pre_force, just before the pair
   style's evaluation, the contact history (and its flags) and the atoms'
   forces and torques are saved, the pair style evaluates with the callback
   of a compute pair/gran/local switched on (PairGran's addflag, the path of
   compute pair/gran/local; ContactTap below keeps no array and hands each
   contact on), and history, flags, forces and torques are put back, so the
   step then runs exactly as it would have. The contacts are computed from the
   very inputs of the step's evaluation (positions, half-step velocities of
   velocity Verlet on owned and ghost atoms, the history before the step), so
   they are the step's forces bit for bit, the store's
   (tests/cpp/test_compute_force_chains.cpp). The cost: one pair loop and
   two copies each of the history and of the forces and torques per
   collected step, nothing on the others.

   Why not compute pair/gran/local's own re-evaluation (compute_pgl(), with
   the history frozen): a contact that slid on the step has its history cut
   back to the Coulomb limit, and evaluated again it no longer exceeds the
   limit, so it gets the tangential damping the step did not give it; on the
   dragged test bed that raised the mean |F| by up to 12 %.

   A contact is taken once across ranks and periodic images: from the pair
   (i, j) of the half neighbour list when both are owned (given from the side
   of the smaller atom id), and from the owner of the smaller id when j is a
   ghost (newton off lists such a pair on both owners' ranks, or twice on one
   rank through a periodic image); j is the image the pair style used.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(contact/tap,FixContactTap)

#else

#ifndef INTRUDER_CONTACT_TAP_H
#define INTRUDER_CONTACT_TAP_H

#include <memory>
#include <vector>

#include "compute_pair_gran_local.h"
#include "fix.h"

namespace intruder {

// One contact of a collected step: i a local atom, j local or ghost (indices
// valid until the next reneighbouring), f_on_i the contact's force on i.
struct TapContact {
  int i, j;
  double f_on_i[3];
};

// The compute pair/gran/local whose add_pair the pair style calls during an
// evaluation with addflag set; it appends to the vector it is pointed at.
class ContactTap : public LAMMPS_NS::ComputePairGranLocal {
 public:
  ContactTap(LAMMPS_NS::LAMMPS *lmp, int &first);
  ~ContactTap() override;
  void init() override { init_cpgl(false); }
  void add_pair(int i, int j, double fx, double fy, double fz, double tor1, double tor2, double tor3,
                double *hist, const double *const contact_point) override;
  void pair_finalize() override {}
  // A dry run of the step's pair evaluation (see above); the contacts of
  // atoms in `groupbit` go to `out` (cleared first).
  void collect(int groupbit, std::vector<TapContact> *out);

 private:
  std::vector<TapContact> *out_ = nullptr;
  int groupbit_ = 0;
  std::vector<double> hist_, ft_;  // saved history; forces and torques
  std::vector<int> flags_;         // saved contact flags
  void save_state();
  void restore_state();
};

}  // namespace intruder

namespace LAMMPS_NS {

class FixContactTap : public Fix {
 public:
  // arg: ID group contact/tap EVERY OWNER (OWNER names the style in errors)
  FixContactTap(class LAMMPS *, int, char **);
  ~FixContactTap() override;
  int setmask() override;
  void init() override;
  void setup_pre_force(int) override;
  void pre_force(int) override;
  double memory_usage() override;

  // the contacts collected on `step` (the present step); an error if that
  // step was not collected
  const std::vector<intruder::TapContact> &contacts(bigint step);

 private:
  bigint every_;
  bigint collected_step_;
  bigint dry_runs_ = 0;    // for the log: how many, and this rank's seconds in them
  double dry_run_s_ = 0.0;
  std::unique_ptr<intruder::ContactTap> tap_;
  std::vector<intruder::TapContact> contacts_;
};

}  // namespace LAMMPS_NS

#endif
#endif
