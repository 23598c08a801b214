/* ----------------------------------------------------------------------
   compute intruder/window: the measuring region that moves with the
   intruder (Fig. 2b of the study): solid volume fraction, grain Froude
   number (Eq. 6) and the vertical stress at the intruder's depth.
   Documentation: compute_intruder_window.txt next to this file.
------------------------------------------------------------------------- */

#ifdef COMPUTE_CLASS

ComputeStyle(intruder/window,ComputeIntruderWindow)

#else

#ifndef LMP_COMPUTE_INTRUDER_WINDOW_H
#define LMP_COMPUTE_INTRUDER_WINDOW_H

#include "compute.h"

namespace LAMMPS_NS {

class ComputeIntruderWindow : public Compute {
 public:
  ComputeIntruderWindow(class LAMMPS *, int &iarg, int narg, char **arg);
  ~ComputeIntruderWindow() override;
  void init() override;
  void compute_vector() override;

  static const int kSizeVector = 9;

 private:
  int intruder_group_;
  int axis_;
  double delta_;        // grain diameter the window is measured in [m]; 0 = intruder's
  double width_;        // window side in x and y [delta]
  double above_;        // window top above the intruder centroid [delta]
  double gravity_;      // |g| [m/s^2]
  bool stress_;         // measure the vertical stress (needs every contact's force)
  class PairGran *pair_;
  class FixContactPropertyAtom *contact_forces_;
};

}  // namespace LAMMPS_NS

#endif
#endif
