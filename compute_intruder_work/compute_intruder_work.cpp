/* ----------------------------------------------------------------------
   compute intruder/work

   The per-step part (contact force on the intruder, the literal path
   integral, the contact power) lives in the internal fix
   intruder/work/state, which this compute creates with ID <ID>_state so
   that it also survives restarts. Energies that are functions of the state
   (kinetic, potential, contact elastic) are evaluated here when the vector
   is requested.
------------------------------------------------------------------------- */

#include "compute_intruder_work.h"

#include <cstring>
#include <string>

#include "error.h"
#include "fix_intruder_work.h"
#include "fix_virtual_spring.h"
#include "group.h"
#include "modify.h"
#include "update.h"

#include "parse.h"

using namespace LAMMPS_NS;
using intruder::quoted;


ComputeIntruderWork::ComputeIntruderWork(LAMMPS *lmp, int &iarg, int narg, char **arg)
    : Compute(lmp, iarg, narg, arg), id_state_(nullptr), state_(nullptr),
      definition_(intruder::WorkDefinition::Energy), audit_(false), readings_(false) {
  const std::string usage =
      "Compute intruder/work: usage: compute ID intruder-group intruder/work spring FIX-ID "
      "[work energy|literal] [audit no|yes] [readings no|yes]";
  auto fail = [&](const std::string &why) { error->all(FLERR, why.c_str()); };

  intruder::Keywords kw("Compute intruder/work", usage,
                        {{"spring", 1, nullptr}, {"work", 1, nullptr}, {"audit", 1, nullptr},
                         {"readings", 1, nullptr}});
  const char *spring_id = nullptr;
  try {
    kw.parse(narg, arg, iarg);
    iarg = narg;
    spring_id = kw.value("spring");
    if (kw.has("work"))
      definition_ = kw.choice("work", {"energy", "literal"}) == 0 ? intruder::WorkDefinition::Energy
                                                                  : intruder::WorkDefinition::Literal;
    if (kw.has("audit")) audit_ = kw.yes_no("audit");
    if (kw.has("readings")) readings_ = kw.yes_no("readings");
  } catch (const intruder::ParseError &e) {
    fail(e.what());
  }
  Fix *f = modify->find_fix_id(spring_id);
  if (!f) fail(std::string("Compute intruder/work: no fix with ID ") + quoted(spring_id));
  if (!dynamic_cast<FixVirtualSpring *>(f))
    fail(std::string("Compute intruder/work: fix ") + quoted(spring_id) + " is of style " +
         quoted(f->style) + ", not virtual/spring");
  if (group->count(igroup) == 0)
    fail(std::string("Compute intruder/work: group ") + quoted(group->names[igroup]) +
         " has no atoms");
  if (f->igroup != igroup)
    error->warning(FLERR, "Compute intruder/work: its group differs from the group of the spring fix");

  // the internal fix holding the per-step state (reused after read_restart)
  const std::string state_id = std::string(id) + "_state";
  id_state_ = new char[state_id.size() + 1];
  strcpy(id_state_, state_id.c_str());
  if (modify->find_fix_id(id_state_) == nullptr) {
    const char *fixarg[6] = {id_state_, group->names[igroup], "intruder/work/state", spring_id,
                             audit_ ? "1" : "0", readings_ ? "1" : "0"};
    modify->add_fix(6, const_cast<char **>(fixarg));
  }
  state_ = dynamic_cast<FixIntruderWork *>(modify->find_fix_id(id_state_));
  if (!state_) fail("Compute intruder/work: could not create its internal fix " + state_id);

  vector_flag = 1;
  size_vector = readings_ ? kSizeReadings : audit_ ? kSizeAudit : kSizeBasic;
  extvector = 0;  // a mixture of quantities; nothing is normalised by atom count
  vector = new double[size_vector];
  for (int i = 0; i < size_vector; i++) vector[i] = 0.0;
}

ComputeIntruderWork::~ComputeIntruderWork() {
  // the fixes may already be gone when LIGGGHTS shuts down
  if (modify->nfix && id_state_ && modify->find_fix_id(id_state_)) modify->delete_fix(id_state_);
  delete[] id_state_;
  delete[] vector;
}

void ComputeIntruderWork::init() {
  state_ = dynamic_cast<FixIntruderWork *>(modify->find_fix_id(id_state_));
  if (!state_) error->all(FLERR, "Compute intruder/work: its internal fix was deleted");
}

void ComputeIntruderWork::compute_vector() {
  invoked_vector = update->ntimestep;
  const FixIntruderWork::Energies e = state_->energies(audit_);
  const FixIntruderWork::Reference &r = state_->reference();
  FixVirtualSpring *s = state_->spring();

  intruder::WorkSplit w;
  w.w_spring = s->state().w_spring - r.w_spring;
  w.w_intruder_energy = (e.ke_intruder - r.ke_intruder) + (e.pe_intruder - r.pe_intruder);
  w.w_intruder_literal = state_->literal_work();

  const double *f = state_->contact_force();
  vector[0] = f[0];
  vector[1] = f[1];
  vector[2] = f[2];
  vector[3] = state_->contact_count();
  vector[4] = state_->wall_force();
  vector[5] = w.w_spring;
  vector[6] = w.w_intruder(definition_);
  vector[7] = w.w_bulk(definition_);
  vector[8] = w.fraction(definition_);
  vector[9] = w.w_intruder_energy;
  vector[10] = w.w_intruder_literal;
  if (readings_) {
    const int axis = s->axis();
    double fn[3], count = 0.0;
    state_->neighbour_force(fn, &count);
    vector[21] = state_->damping_force()[axis];
    vector[22] = state_->viscous_dissipation();
    vector[23] = state_->friction_dissipation();
    vector[24] = fn[axis];
    vector[25] = count;
  }
  if (!audit_) return;

  intruder::EnergyAudit a;
  a.w_puller = s->state().w_puller - r.w_puller;
  a.d_ke_intruder = e.ke_intruder - r.ke_intruder;
  a.d_e_spring = s->compute_vector(7) - r.e_spring;
  a.d_ke_bulk = (e.ke_all - e.ke_intruder) - (r.ke_all - r.ke_intruder);
  a.d_pe = e.pe_all - r.pe_all;
  a.d_e_contact = e.e_contact - r.e_contact;
  a.w_contact = state_->contact_work();
  vector[11] = a.w_puller;
  vector[12] = a.d_ke_intruder;
  vector[13] = a.d_e_spring;
  vector[14] = a.d_ke_bulk;
  vector[15] = a.d_pe;
  vector[16] = a.d_e_contact;
  vector[17] = a.dissipation();
  vector[18] = a.residual();
  vector[19] = a.relative_residual();
  vector[20] = a.w_contact;
}
