/* ----------------------------------------------------------------------
   compute force/chains: the strong-force-chain walk of the study's
   Section 3 (force_chain_walk.h) on the contacts of a running simulation.
   Documentation: compute_force_chains.txt next to this file.
------------------------------------------------------------------------- */

#ifdef COMPUTE_CLASS

ComputeStyle(force/chains,ComputeForceChains)

#else

#ifndef LMP_COMPUTE_FORCE_CHAINS_H
#define LMP_COMPUTE_FORCE_CHAINS_H

#include <vector>

#include "compute.h"
#include "force_chain_walk.h"

namespace LAMMPS_NS {

class ComputeForceChains : public Compute {
 public:
  ComputeForceChains(class LAMMPS *, int &iarg, int narg, char **arg);
  ~ComputeForceChains() override;
  void init() override;
  void compute_vector() override;
  void compute_local() override;
  double memory_usage() override;

  static const int kSizeVector = 10;
  static const int kLocalColumns = 5;

 private:
  int intruder_group_;
  bigint every_;
  bigint last_step_;
  intruder::ForceChainParams params_;
  class PairGran *pair_;
  class FixContactPropertyAtom *contact_forces_;
  std::vector<double> rows_;  // local array storage, rank 0 only
  std::vector<double *> row_ptrs_;
  // kept between evaluations, so that an evaluation allocates nothing new
  std::vector<double> mine_, packed_;
  std::vector<int> counts_, offsets_;
  std::vector<intruder::Contact> contacts_;  // rank 0 only
  intruder::ForceChainWorkspace workspace_;

  void evaluate();
  void gather_contacts();
};

}  // namespace LAMMPS_NS

#endif
#endif
