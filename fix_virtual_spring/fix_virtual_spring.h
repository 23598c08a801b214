/* ----------------------------------------------------------------------
   fix virtual/spring: a grain intruder dragged by a virtual spring whose
   far end (the tether) moves at a constant velocity (Eq. 3 of the study).
   Documentation: fix_virtual_spring.txt next to this file.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(virtual/spring,FixVirtualSpring)

#else

#ifndef LMP_FIX_VIRTUAL_SPRING_H
#define LMP_FIX_VIRTUAL_SPRING_H

#include <vector>

#include "fix.h"
#include "virtual_spring_core.h"

namespace LAMMPS_NS {

class FixVirtualSpring : public Fix {
 public:
  FixVirtualSpring(class LAMMPS *, int, char **);
  ~FixVirtualSpring() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void setup_pre_neighbor() override;
  void pre_neighbor() override;
  void post_force(int) override;
  void end_of_step() override;
  double compute_scalar() override;
  double compute_vector(int) override;
  void write_restart(FILE *) override;
  void restart(char *) override;

  // read-only access for computes that build on the spring (intruder/work)
  int axis() const { return axis_; }
  const intruder::SpringParams &params() const { return params_; }
  const intruder::SpringState &state() const { return state_; }
  double tension() const { return tension_; }
  double intruder_position() const { return xcm_; }
  double intruder_velocity() const { return vcm_; }
  // the spring's force on local atom i in this step (zero off the group): along
  // axis(), or along the wire to the guide point
  void force_on(int i, double f[3]) const;

 private:
  int axis_;                        // 0, 1, 2 for x, y, z
  intruder::SpringParams params_;
  intruder::SpringState state_;
  bigint natoms_;                   // atoms in the group at setup
  double xcm_, vcm_, mass_, tension_;
  double tmax_;                     // stop when |T| exceeds it (0: never)
  bool tmax_given_;                 // tmax in the command (else a restart file's applies)
  bool tether_given_;               // tether POS in the command (wins over a restart file's)
  double tether_arg_;               // that POS
  bool guide_;                      // the wire runs through guide_pt_
  double guide_pt_[3];
  bool tether3d_;                   // T = K |P - r_cm| toward the tether point P (tether3d yes)
  bool rotate_;                     // rotate no: the intruder's torque and spin are held at 0
  double tether_pt_[3];             // P: the tether along the axis, the start centre across it
  double rcm_[3];                   // centre of mass (unwrapped)
  double dir_[3];                   // unit direction of the force on the intruder
  double q_;                        // spring coordinate: T = K (tether - q_)
  double wire_;                     // |guide - r_cm| with a guide

  std::vector<int> members_;        // local indices of the group's atoms (since the last
                                    // reneighboring: atoms only move between ranks then)
  void find_members();
  void reduce_position(double tether);  // sets xcm_, mass_, q_, dir_ (tether: the tether position
                                       // the force is evaluated with); checks the atom count
  double tether_step(double dt) const;  // how far the tether moves in the next step
  void reduce_velocity();           // sets vcm_
  void check_resolved();            // the spring's period and the tether's step against dt
  void apply_force();
  void hold_rotation(bool zero_omega);  // rotate no: zero the group's torque (and spin)
};

}  // namespace LAMMPS_NS

#endif
#endif

/* ERROR/WARNING messages:

E: Fix virtual/spring: ...

Each message names the bad argument or the condition; see the doc page.

*/
