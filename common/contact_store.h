// Every grain-grain contact once, from LIGGGHTS' per-contact store.
//
// PairGran::do_store_contact_forces() makes the pair style keep, for every
// local atom, the ids of its contact partners and each contact's force and
// torque on that atom (fx fy fz tx ty tz). A contact appears in the lists of
// both its atoms, possibly on different ranks; taking it from the atom with
// the smaller id counts it exactly once across ranks and periodic images.
#ifndef INTRUDER_CONTACT_STORE_H
#define INTRUDER_CONTACT_STORE_H

#include <cstdio>

#include "atom.h"
#include "domain.h"
#include "error.h"
#include "fix_contact_property_atom.h"
#include "lammps.h"

namespace intruder {

// Calls visit(i, j, f_on_i) for every contact of every local atom i whose
// partner has a larger atom id: j is the closest image of the partner (a
// local or ghost index), f_on_i the contact's force and torque on i.
template <typename Visit>
void for_each_contact_once(LAMMPS_NS::LAMMPS *lmp, LAMMPS_NS::FixContactPropertyAtom *store,
                           Visit visit) {
  LAMMPS_NS::Atom *atom = lmp->atom;
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++) {
    const int np = store->get_npartners(i);
    for (int p = 0; p < np; p++) {
      const int partner = store->partner(i, p);
      if (partner <= atom->tag[i]) continue;  // taken from the other atom's side
      int j = atom->map(partner);
      if (j < 0) {
        char msg[160];
        snprintf(msg, sizeof msg, "contact partner %d of atom %d is not on this rank (not even as a ghost)",
                 partner, static_cast<int>(atom->tag[i]));
        lmp->error->one(FLERR, msg);
      }
      visit(i, lmp->domain->closest_image(i, j), static_cast<const double *>(store->contacthistory(i, p)));
    }
  }
}

}  // namespace intruder

#endif
