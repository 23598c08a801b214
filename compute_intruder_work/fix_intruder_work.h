/* ----------------------------------------------------------------------
   fix intruder/work/state: internal fix created by compute intruder/work.
   It does the per-step part of the accounting (the contact force on the
   intruder, the path integral of Eq. 7 read literally, the contact power of
   the energy audit), keeps the reference state of the integrals and carries
   both through restart files. Not meant to be used directly.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(intruder/work/state,FixIntruderWork)

#else

#ifndef LMP_FIX_INTRUDER_WORK_H
#define LMP_FIX_INTRUDER_WORK_H

#include <vector>

#include "fix.h"
#include "work_budget.h"

namespace LAMMPS_NS {

class FixIntruderWork : public Fix {
 public:
  // arg: ID group intruder/work/state SPRING-FIX-ID audit(0|1) [readings(0|1)]
  FixIntruderWork(class LAMMPS *, int, char **);
  ~FixIntruderWork() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void setup_pre_neighbor() override;
  void pre_neighbor() override;
  void post_force(int) override;
  void end_of_step() override;
  void write_restart(FILE *) override;
  void restart(char *) override;

  // values of the last measurement (all ranks)
  const double *contact_force() const { return f_intr_; }   // F_intr, Eq. 4 [N]
  double contact_count() const { return n_contacts_; }
  double wall_force() const { return f_wall_; }              // along the axis [N]
  double literal_work() const { return literal_.value; }     // int F_intr dx [J]
  double contact_work() const { return contact_work_.value; } // int sum(F.v + tau.w) dt [J]

  // the F_intr readings (readings 1), docs: compute_intruder_work.txt
  const double *damping_force() const { return f_damp_; }    // dashpot part of F_intr [N]
  double viscous_dissipation() const { return d_visc_.value; }   // int dashpot power [J]
  double friction_dissipation() const { return d_fric_.value; }  // int sliding power [J]
  // net contact force on the grains touching the intruder, and their number (collective)
  void neighbour_force(double f[3], double *count);

  // the state at the start of the accounting
  struct Reference {
    double ke_intruder = 0.0, pe_intruder = 0.0, ke_all = 0.0, pe_all = 0.0;
    double e_contact = 0.0, w_spring = 0.0, w_puller = 0.0, e_spring = 0.0;
  };
  const Reference &reference() const { return ref_; }

  // state functions, collective (MPI_Allreduce): energies right now
  struct Energies {
    double ke_intruder, pe_intruder, ke_all, pe_all, e_contact;
  };
  Energies energies(bool with_contacts);

  class FixVirtualSpring *spring() const { return spring_; }

 private:
  char *spring_id_;
  bool audit_;
  bool readings_;
  class FixVirtualSpring *spring_;
  class PairGran *pair_;
  std::vector<class FixVirtualSpring *> springs_;    // every spring: their forces are not contacts
  std::vector<class FixPropertyAtom *> wall_forces_;
  double gravity_[3];
  int gravity_groupbit_;              // the atoms fix gravity acts on
  std::vector<double> y_eff_, g_eff_;  // (ntypes+1)^2, row-major
  std::vector<double> beta_, mu_;      // damping ratio ln e / sqrt(ln^2 e + pi^2), friction

  bool referenced_;
  Reference ref_;
  intruder::PathIntegral literal_;
  intruder::TimeIntegral contact_work_;
  double f_intr_[3], n_contacts_, f_wall_;
  double f_damp_[3];
  intruder::TimeIntegral d_visc_, d_fric_;
  void measure_damping(double *p_visc, double *p_fric);
  const double *stored_shear(int i, int j) const;

  void measure(double *power);
  double contact_energy_local();
  void setup_materials();
  void check_forces();
  void find_candidates();
  int count_contacts() const;
  std::vector<int> intruder_local_;  // the group's local atoms, since the last reneighboring
  std::vector<int> candidates_;      // atoms (local or ghost) that can touch them before the next
};

}  // namespace LAMMPS_NS

#endif
#endif
