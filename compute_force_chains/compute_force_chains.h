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

#include <cstdint>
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

  static const int kSizeVector = 16;
  static const int kLocalColumns = 5;
  static const int kRoundBlock = 16;  // contacts per rank per MPI_Allgather of a round

 private:
  int intruder_group_;
  bigint every_;
  bigint last_step_;
  bool verify_;
  tagint intruder_id_;
  intruder::ForceChainParams params_;
  class PairGran *pair_;
  class FixContactPropertyAtom *contact_forces_;
  char *id_tap_ = nullptr;                      // the internal fix contact/tap (contacts recompute)
  class FixContactTap *tap_ = nullptr;         // null with contacts store
  std::vector<double> rows_;  // local array storage, rank 0 only
  std::vector<double *> row_ptrs_;
  // kept between evaluations, so that an evaluation allocates nothing new
  std::vector<intruder::Contact> owned_;   // this rank's contacts (taken once, see contact_store.h)
  std::vector<int> strong_;                // indices into owned_ of the strong ones
  std::vector<int> at_start_, at_;         // strong contacts at each local/ghost index (CSR)
  std::vector<char> sent_;                 // per strong_ entry: already sent in a round
  std::vector<intruder::Contact> send_, recv_, block_, rest_;
  std::vector<int> counts_, displs_;       // the rest of a round: bytes per rank and offsets
  std::vector<std::int64_t> request_;
  std::vector<std::int64_t> expanded_;     // grains whose contacts every rank has shared
  intruder::StrongFrontier frontier_;      // what every rank knows: the same on all ranks
  intruder::StrongFrontier ahead_;         // this rank's look ahead within its own contacts
  intruder::ForceChainWorkspace workspace_;
  // diagnostics (vector elements 11-16): this rank's cumulative seconds
  bigint evaluations_;
  double rounds_, rounds_sum_, gathered_;
  double t_local_, t_rounds_, t_walk_;

  void evaluate();
  void share_own(std::int64_t id);
  void verify(const intruder::ForceChainResult &r, const intruder::ForceChainParams &p);
};

}  // namespace LAMMPS_NS

#endif
#endif
