// The strong-force-chain walk of the paper's Section 3 (after Tordesillas et
// al. 2014), free of LIGGGHTS types: a list of contacts in, force chains out.
//
// Rules (every threshold is a field of ForceChainParams):
//
//  1. Strong contacts.  A contact is strong when |F| > f * mean(|F|), the mean
//     taken over ALL contacts of the input (f = strong_factor, 0.5; the sum
//     is exact, see ExactSum).  The
//     comparison is strict: a contact exactly at the threshold is weak.  Only
//     strong contacts take part in the walk.
//  2. One walk.  Start at the intruder, pick one of its strong contacts
//     uniformly at random and move to that grain.  From a grain b reached
//     through the contact vector u = x_b - x_a, pick uniformly at random one
//     strong contact (b, c) whose contact vector w = x_c - x_b makes an angle
//     <= theta with u, where cos(angle) = u.w / (|u| |w|) (theta = 45 deg);
//     repeat until no contact qualifies.  A grain already in the current
//     chain is never entered again: contacts leading to one are removed from
//     the candidates before the pick (they do not end the walk by being
//     picked); see "Revisits" below.  The first contact has no angle test.
//  3. Loops.  Walks are repeated.  A chain is identified by its ordered id
//     sequence and counted once (the unique chains, M).  After every walk the
//     loop counter q is incremented and the walk stops as soon as
//     q > loop_factor * M (loop_factor = 5).  A walk of zero contacts (the
//     intruder has no strong contact) is not a chain, so such a call ends
//     after one loop with zero chains.
//  4. Classes.  The length of a chain is its number of contacts, the
//     intruder's own contact included.  "under": < short_min (1-2 contacts),
//     "short": short_min..long_min-1 (3-5), "long": >= long_min (6+).
//  5. Forces.  Along each chain the force of every step is the force exerted
//     by the previous grain on the next one (the input force, negated when the
//     contact is walked from its second grain to its first).  Two sums of its
//     component along `axis` are reported:
//       F_SF_per_chain = sum_p sum_{i in chain p} F_(i,p)        (Eq. 5, literal:
//                        a contact shared by two chains counts twice);
//       F_SF_union     = sum over the distinct contacts appearing in any chain,
//                        each oriented as in the walk where it first appeared.
//
// Revisits.  A grain may appear at most once in a chain, so chains are simple
// paths, every walk ends after at most (number of grains - 1) steps and the
// number of distinct chains is finite, which makes the q > loop_factor * M
// rule terminate.  With revisits allowed a walk could circle for ever (eight
// grains on an octagon turn by exactly 45 degrees at every step), so this is a
// hard rule, not an option.  Walking straight back along the arrival contact
// is excluded by the same rule (it would need theta = 180 anyway).
//
// Randomness.  Each call seeds its own std::mt19937_64 with params.seed, so a
// call is a pure function of its input.  A pick among k >= 2 candidates uses
// Lemire's multiply-and-reject method on the upper 32 bits of one 64-bit
// draw (see pick_uniform()): unbiased and specified bit for bit, unlike
// std::uniform_int_distribution whose output is implementation-defined.  When
// only one candidate exists no number is drawn.
//
// Order independence.  The candidates of a grain are ordered by neighbour id,
// and sum(|F|) is exact (ExactSum: integer limbs, so the sum does not depend
// on the order of the terms), so any permutation of the input contacts, and
// any swap of a contact's two grains (with the branch vector and force
// negated, as Newton's third law requires), gives bit-identical chains, forces
// and sums.  Only the reported input indices of the contacts follow the input
// order.  This lets a LIGGGHTS adapter take contacts from any number of MPI
// ranks in any order, and sum |F| on each rank with one reduction.
//
// Distributed evaluation.  A walk only ever reads the strong contacts of the
// grains it enters, and it enters only grains reachable from the intruder
// through strong contacts that turn by <= theta at every grain.  With 45
// degrees that set is small (a cone holds ~15 % of a grain's contacts, so
// fewer than one continuation per step on average).  StrongFrontier finds it
// level by level from the contacts gathered so far, and
// find_force_chains_strong() walks on exactly those contacts with the mean
// and the strong count of the whole network given: the same candidates in the
// same order, the same draws, hence the same chains, bit for bit, as
// find_force_chains() on every contact.
#ifndef INTRUDER_FORCE_CHAIN_WALK_H
#define INTRUDER_FORCE_CHAIN_WALK_H

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <vector>

namespace intruder {

// One contact between two grains.  Each pair of grains may appear once (in
// either orientation); self contacts, non-finite values and zero-length
// branch vectors are rejected.
struct Contact {
  std::int64_t id1 = 0;         // atom id of the first grain
  std::int64_t id2 = 0;         // atom id of the second grain
  double branch[3] = {0, 0, 0}; // x_2 - x_1, minimum image [m]
  double force[3] = {0, 0, 0};  // force exerted BY grain 1 ON grain 2 [N]
};

struct ForceChainParams {
  std::int64_t intruder_id = 0;  // atom id where every walk starts
  double strong_factor = 0.5;    // f: strong when |F| > f * mean|F|; >= 0
  double theta_deg = 45.0;       // max angle between successive contacts [deg], (0, 180]
  double loop_factor = 5.0;      // stop when loops q > loop_factor * M; >= 1
  int short_min = 3;             // shortest "short" chain [contacts], >= 1
  int long_min = 6;              // shortest "long" chain [contacts], >= short_min
  int axis = 0;                  // force component summed in F_SF: 0 x, 1 y, 2 z
  std::uint64_t seed = 10007;    // seed of the call's std::mt19937_64
  std::int64_t max_loops = 0;    // safety cap on q (0 = none, the paper's rule); >= 0
};

// One chain: grains ids[0] (the intruder), ids[1], ..., ids[n], joined by the
// n = size() contacts.  Step s goes from ids[s] to ids[s+1] through input
// contact contact[s]; force[s] is the force exerted by ids[s] on ids[s+1] [N].
struct ForceChain {
  std::vector<std::int64_t> ids;                 // shape (n+1)
  std::vector<std::size_t> contact;              // shape (n), indices into the input
  std::vector<std::array<double, 3>> force;      // shape (n, 3) [N]
  std::size_t size() const { return contact.size(); }
};

enum class ChainClass { Under, Short, Long };

struct ForceChainResult {
  std::vector<ForceChain> chains;  // the unique chains, in order of discovery
  std::int64_t loops = 0;          // q: walks performed
  std::size_t n_unique = 0;        // M = chains.size()
  std::size_t n_short = 0;         // short_min <= size < long_min
  std::size_t n_long = 0;          // size >= long_min
  std::size_t n_under = 0;         // size < short_min
  double mean_length = 0.0;        // mean size() over the unique chains (0 if none) [contacts]
  double mean_force = 0.0;         // mean |F| over all input contacts (0 if none) [N]
  double strong_threshold = 0.0;   // f * mean_force [N]
  std::size_t n_strong = 0;        // number of strong contacts in the input
  double f_sf_union = 0.0;         // see rule 5 [N]
  double f_sf_per_chain = 0.0;     // Eq. 5, see rule 5 [N]
  bool hit_max_loops = false;      // true if stopped by params.max_loops, not by the rule
};

// Find the strong force chains starting at params.intruder_id.
// `contacts` points to n < 2^30 contacts (may be null when n == 0).  An intruder
// without any (strong) contact gives zero chains after one loop.
// Throws std::invalid_argument naming the bad value for invalid parameters
// or contacts (including a pair of grains given twice).
ForceChainResult find_force_chains(const Contact *contacts, std::size_t n,
                                   const ForceChainParams &params);

// Scratch memory of find_force_chains() (the contact graph, per-contact and
// per-grain flags, the walk's path).  A caller that walks often keeps one and
// passes it to every call: the buffers keep their capacity, so a call with
// about as many contacts as the last one allocates nothing and touches no
// fresh pages.  (compute force/chains calls every few steps with ~10^5
// contacts; without it each call allocated ~10 MB that the kernel faulted in
// again, on rank 0 only, while the other ranks waited.)  The result does not
// depend on the workspace or on what it held before.  Not thread-safe: one
// workspace per concurrent caller.
class ForceChainWorkspace {
 public:
  ForceChainWorkspace();
  ~ForceChainWorkspace();
  ForceChainWorkspace(const ForceChainWorkspace &) = delete;
  ForceChainWorkspace &operator=(const ForceChainWorkspace &) = delete;
  std::size_t bytes() const;  // capacity held now (the sets' nodes excluded)
  struct Buffers;
  std::unique_ptr<Buffers> buffers;
};

ForceChainResult find_force_chains(const Contact *contacts, std::size_t n,
                                   const ForceChainParams &params, ForceChainWorkspace &workspace);

inline ForceChainResult find_force_chains(const std::vector<Contact> &contacts,
                                          const ForceChainParams &params) {
  return find_force_chains(contacts.data(), contacts.size(), params);
}

// Walk on strong contacts gathered elsewhere: `strong` must hold every strong
// contact (|F| > strong_factor * mean_force) of every grain a walk can enter
// (StrongFrontier gives them), and only strong contacts (a weak one is
// rejected).  mean_force and n_strong are those of the whole network (the
// caller reduces them; mean_force = ExactSum / number of contacts, as in
// find_force_chains()).  Same result as find_force_chains() on the whole
// network, except ForceChain::contact, which indexes `strong`.
ForceChainResult find_force_chains_strong(const Contact *strong, std::size_t n,
                                          const ForceChainParams &params, double mean_force,
                                          std::size_t n_strong, ForceChainWorkspace &workspace);

// |F| of a contact as the walk computes it (sqrt(fx^2 + fy^2 + fz^2)); the
// strong test of a caller that filters contacts must use this.
inline double force_magnitude(const Contact &c) {
  return std::sqrt(c.force[0] * c.force[0] + c.force[1] * c.force[1] + c.force[2] * c.force[2]);
}

// Exact sum of non-negative finite doubles: each term is added as an integer
// (53-bit mantissa shifted to its exponent) into 32-bit limbs held in signed
// 64-bit words, so the sum is independent of the order of the terms and of
// how they are split between partial sums.  Partial sums merge by adding
// their limbs (MPI_Allreduce with MPI_SUM on `limb`, after normalize()).
// value() rounds the exact sum to a double, deterministically (the
// normalized limbs are unique); |value - exact| <= 1 ulp.
class ExactSum {
 public:
  static constexpr int kLimbs = 70;  // bit 0 = 2^-1074; 70 * 32 bits reach past 2^1024
  std::int64_t limb[kLimbs];
  ExactSum() { clear(); }
  void clear();
  void add(double v);  // v finite and >= 0, else std::invalid_argument
  void add(const ExactSum &other);
  void normalize();    // carries: every limb in [0, 2^32); needed before an MPI_SUM of > 2^30 terms
  double value() const;
 private:
  std::int64_t pending_ = 0;  // terms added since the last normalize()
};

// The grains a walk from the intruder can enter, found level by level.  A
// state is a contact walked in one direction; from the intruder every strong
// contact is a state, and from a state a -> b every strong contact b -> c
// (c != a) that passes the walk's angle test (the same arithmetic) is one.
// Revisits are allowed here, so the states are a superset of every walk's
// steps; the states also go on through the known contacts of a grain not yet
// expanded.  Usage: reset(); then repeatedly next() gives the reachable
// grains whose contacts are not all known yet (ascending id); the caller adds every strong
// contact of those grains (each contact once) and marks each grain
// expanded(); when next() is empty, contacts() holds every strong contact
// of every grain any walk can enter: the input of find_force_chains_strong().
class StrongFrontier {
 public:
  StrongFrontier();
  ~StrongFrontier();
  StrongFrontier(const StrongFrontier &) = delete;
  StrongFrontier &operator=(const StrongFrontier &) = delete;
  void reset(std::int64_t intruder_id, double theta_deg);
  void add(const Contact &c);
  void expanded(std::int64_t id);
  const std::vector<std::int64_t> &next();
  const std::vector<Contact> &contacts() const;
  std::size_t states() const;  // reachable states found by the last next()
  std::size_t bytes() const;
  struct Data;
  std::unique_ptr<Data> data;
};

// One rank's look ahead in a round of the distributed evaluation.  `known`
// is what every rank knows (the shared contacts; `expanded`: the grains
// every rank has shared), `request` the grains asked for in this round and
// `send` this rank's contacts of them.  `ahead` (a scratch frontier) follows
// the walk's states from there as far as this rank's own strong contacts go:
// share_own(id) appends this rank's not yet shared strong contacts at grain
// id to `send`, and the loop ends when no new grain is reached.  `ahead`
// takes the requested grains as complete although other ranks may hold more
// of their contacts, so it can miss grains but never reach one a walk cannot
// enter: `send` only gains contacts that a later round would have asked for.
void look_ahead(StrongFrontier &ahead, const StrongFrontier &known, std::int64_t intruder_id,
                double theta_deg, const std::vector<std::int64_t> &expanded,
                const std::vector<std::int64_t> &request, std::vector<Contact> &send,
                const std::function<void(std::int64_t)> &share_own);

// Class of a chain of n_contacts contacts under params.short_min / long_min.
ChainClass classify_chain(std::size_t n_contacts, const ForceChainParams &params);

// Uniform index in [0, k) from one or more draws of `rng` (k >= 1; throws
// std::invalid_argument for k == 0).  Lemire (2019), "Fast random integer
// generation in an interval": with x the upper 32 bits of a draw, m = x * k
// (64-bit); the index is m >> 32, and a draw whose low half (m mod 2^32) is
// below 2^32 mod k is rejected and redrawn, which removes the bias exactly.
// Uses only 64-bit unsigned arithmetic, so it is the same on every platform.
std::uint32_t pick_uniform(std::mt19937_64 &rng, std::uint32_t k);

// branch = xj - xi, each periodic dimension d wrapped to the nearest image:
// branch[d] -= box_length[d] * round(branch[d] / box_length[d]) (any number of
// box lengths; a separation of exactly half a box maps to -L/2 when positive
// and +L/2 when negative, so minimum_image(i,j) = -minimum_image(j,i)).
// Lengths in metres; box_length[d] must be finite and > 0 where periodic[d].
// Throws std::invalid_argument for non-finite input.
void minimum_image(const double xi[3], const double xj[3], const double box_length[3],
                   const bool periodic[3], double branch[3]);

}  // namespace intruder

#endif
