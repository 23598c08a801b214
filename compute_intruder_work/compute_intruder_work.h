/* ----------------------------------------------------------------------
   compute intruder/work: the force on the intruder (Eq. 4), the work split
   of Eq. 7 and, optionally, an energy audit of the whole run.
   Documentation: compute_intruder_work.txt next to this file.
------------------------------------------------------------------------- */

#ifdef COMPUTE_CLASS

ComputeStyle(intruder/work,ComputeIntruderWork)

#else

#ifndef LMP_COMPUTE_INTRUDER_WORK_H
#define LMP_COMPUTE_INTRUDER_WORK_H

#include "compute.h"
#include "work_budget.h"

namespace LAMMPS_NS {

class ComputeIntruderWork : public Compute {
 public:
  ComputeIntruderWork(class LAMMPS *, int &iarg, int narg, char **arg);
  ~ComputeIntruderWork() override;
  void init() override;
  void compute_vector() override;

  static const int kSizeBasic = 11;
  static const int kSizeAudit = 21;
  static const int kSizeReadings = 26;  // readings yes: elements 22-26 (12-21 are 0 without audit)

 private:
  char *id_state_;
  class FixIntruderWork *state_;
  intruder::WorkDefinition definition_;
  bool audit_;
  bool readings_;
};

}  // namespace LAMMPS_NS

#endif
#endif
