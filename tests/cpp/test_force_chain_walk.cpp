// The strong-force-chain walk (compute_force_chains/force_chain_walk.h) on
// small networks whose chains, loop counts and force sums are fixed by
// construction.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "force_chain_walk.h"

using namespace intruder;

namespace {

const double kPi = 3.14159265358979323846;

struct Vec {
  double x, y, z;
};

Contact make_contact(std::int64_t a, std::int64_t b, Vec branch, Vec force) {
  Contact c;
  c.id1 = a;
  c.id2 = b;
  c.branch[0] = branch.x;
  c.branch[1] = branch.y;
  c.branch[2] = branch.z;
  c.force[0] = force.x;
  c.force[1] = force.y;
  c.force[2] = force.z;
  return c;
}

// Grains at given positions, a contact for each listed pair, force `f` along
// the branch direction scaled to magnitude `mag` (exerted by first on second).
struct Network {
  std::vector<Vec> pos;  // pos[id]
  std::vector<Contact> contacts;
  void add(std::int64_t a, std::int64_t b, double mag = 1.0) {
    const Vec &pa = pos[a], &pb = pos[b];
    const Vec d{pb.x - pa.x, pb.y - pa.y, pb.z - pa.z};
    const double l = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    contacts.push_back(make_contact(a, b, d, {mag * d.x / l, mag * d.y / l, mag * d.z / l}));
  }
};

ForceChainParams params_for(std::int64_t intruder) {
  ForceChainParams p;
  p.intruder_id = intruder;
  return p;
}

std::vector<std::int64_t> ids(std::initializer_list<std::int64_t> l) { return l; }

// The chains as id sequences, sorted (discovery order depends on the draws).
std::vector<std::vector<std::int64_t>> sorted_ids(const ForceChainResult &r) {
  std::vector<std::vector<std::int64_t>> out;
  for (const ForceChain &c : r.chains) out.push_back(c.ids);
  std::sort(out.begin(), out.end());
  return out;
}

// Expect std::invalid_argument whose message contains `needle`.
template <class F>
void expect_invalid(F &&f, const std::string &needle) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one naming '" << needle << "'";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' does not name '" << needle << "'";
  }
}

// Intruder 0 at the origin, grain 1 at (1,0,0), grain 2 reached from 1 by a
// unit contact turning by `deg` degrees in the x-y plane.
Network bend(double deg) {
  Network n;
  const double a = deg * kPi / 180.0;
  n.pos = {{0, 0, 0}, {1, 0, 0}, {1 + std::cos(a), std::sin(a), 0}};
  n.add(0, 1);
  n.add(1, 2);
  return n;
}

// Intruder 0 - grain 1 - {2, 3}: both continuations turn by 30 degrees.
Network fork_network() {
  Network n;
  const double c = std::cos(kPi / 6), s = std::sin(kPi / 6);
  n.pos = {{0, 0, 0}, {1, 0, 0}, {1 + c, s, 0}, {1 + c, -s, 0}};
  n.add(0, 1);
  n.add(1, 2);
  n.add(1, 3);
  return n;
}

// Intruder 0 with straight arms of the given numbers of contacts along
// +x, -x, +y, -y, +z, -z (grains numbered arm by arm from 1).
Network arms(const std::vector<int> &lengths) {
  const Vec dir[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  Network n;
  n.pos.push_back({0, 0, 0});
  for (std::size_t a = 0; a < lengths.size(); a++) {
    std::int64_t prev = 0;
    for (int k = 1; k <= lengths[a]; k++) {
      n.pos.push_back({k * dir[a].x, k * dir[a].y, k * dir[a].z});
      const auto id = static_cast<std::int64_t>(n.pos.size() - 1);
      n.add(prev, id);
      prev = id;
    }
  }
  return n;
}

// A disordered network: jittered simple-cubic 6x6x6 lattice, contacts up to
// 1.5 spacings (axis and face-diagonal neighbours, so chains branch),
// exponential force magnitudes.  The intruder is id 1 + 3 + 3*6 + 3*36.
Network disordered(std::uint64_t seed) {
  const int m = 6;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.15, 0.15);
  std::exponential_distribution<double> mag(1.0);
  Network n;
  n.pos.push_back({0, 0, 0});  // id 0 unused
  for (int k = 0; k < m; k++)
    for (int j = 0; j < m; j++)
      for (int i = 0; i < m; i++) n.pos.push_back({i + jitter(rng), j + jitter(rng), k + jitter(rng)});
  for (std::int64_t a = 1; a < static_cast<std::int64_t>(n.pos.size()); a++)
    for (std::int64_t b = a + 1; b < static_cast<std::int64_t>(n.pos.size()); b++) {
      const double dx = n.pos[b].x - n.pos[a].x, dy = n.pos[b].y - n.pos[a].y,
                   dz = n.pos[b].z - n.pos[a].z;
      if (dx * dx + dy * dy + dz * dz < 1.5 * 1.5) n.add(a, b, mag(rng));
    }
  return n;
}
const std::int64_t kDisorderedIntruder = 1 + 3 + 3 * 6 + 3 * 36;

}  // namespace

TEST(ForceChainWalk, StraightChainOfSevenGrainsIsOneLongChain) {
  const Network n = arms({6});
  const ForceChainResult r = find_force_chains(n.contacts, params_for(0));
  ASSERT_EQ(r.n_unique, 1u);
  EXPECT_EQ(r.chains[0].ids, ids({0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(r.chains[0].size(), 6u);
  for (std::size_t s = 0; s < 6; s++) {
    EXPECT_EQ(r.chains[0].contact[s], s);
    EXPECT_EQ(r.chains[0].force[s][0], 1.0);
  }
  EXPECT_EQ(r.n_long, 1u);
  EXPECT_EQ(r.n_short, 0u);
  EXPECT_EQ(r.n_under, 0u);
  EXPECT_EQ(r.mean_length, 6.0);
  EXPECT_EQ(r.loops, 6);  // q > 5 * 1
  EXPECT_EQ(r.mean_force, 1.0);
  EXPECT_EQ(r.strong_threshold, 0.5);
  EXPECT_EQ(r.n_strong, 6u);
  EXPECT_EQ(r.f_sf_per_chain, 6.0);
  EXPECT_EQ(r.f_sf_union, 6.0);
  EXPECT_FALSE(r.hit_max_loops);
}

TEST(ForceChainWalk, BendOf44DegreesContinuesAnd46Stops) {
  const ForceChainResult r44 = find_force_chains(bend(44.0).contacts, params_for(0));
  ASSERT_EQ(r44.n_unique, 1u);
  EXPECT_EQ(r44.chains[0].ids, ids({0, 1, 2}));
  const ForceChainResult r46 = find_force_chains(bend(46.0).contacts, params_for(0));
  ASSERT_EQ(r46.n_unique, 1u);
  EXPECT_EQ(r46.chains[0].ids, ids({0, 1}));
  // theta is a parameter: 46 degrees passes under theta = 50
  ForceChainParams p = params_for(0);
  p.theta_deg = 50.0;
  EXPECT_EQ(find_force_chains(bend(46.0).contacts, p).chains[0].size(), 2u);
}

TEST(ForceChainWalk, AngleEqualToThetaContinues) {
  // (1,0,0) then (0,1,0): cos = 0 exactly, theta = 90 -> angle <= theta
  ForceChainParams p = params_for(0);
  p.theta_deg = 90.0;
  const ForceChainResult r = find_force_chains(bend(90.0).contacts, p);
  EXPECT_EQ(r.chains.at(0).ids, ids({0, 1, 2}));
  p.theta_deg = 89.999;
  EXPECT_EQ(find_force_chains(bend(90.0).contacts, p).chains.at(0).ids, ids({0, 1}));
  // theta = 180 accepts even a reversal by 179 degrees
  p.theta_deg = 180.0;
  EXPECT_EQ(find_force_chains(bend(179.0).contacts, p).chains.at(0).ids, ids({0, 1, 2}));
}

TEST(ForceChainWalk, ForkGivesTwoUniqueChains) {
  const ForceChainResult r = find_force_chains(fork_network().contacts, params_for(0));
  EXPECT_EQ(r.n_unique, 2u);
  EXPECT_EQ(sorted_ids(r), (std::vector<std::vector<std::int64_t>>{{0, 1, 2}, {0, 1, 3}}));
  EXPECT_EQ(r.loops, 11);  // q > 5 * 2
  EXPECT_EQ(r.n_under, 2u);
  EXPECT_EQ(r.mean_length, 2.0);
}

TEST(ForceChainWalk, DuplicatesAreNotCounted) {
  // one possible path, walked loop_factor * 1 + 1 times
  const Network n = arms({4});
  for (double lf : {1.0, 5.0, 20.0}) {
    ForceChainParams p = params_for(0);
    p.loop_factor = lf;
    const ForceChainResult r = find_force_chains(n.contacts, p);
    EXPECT_EQ(r.n_unique, 1u);
    EXPECT_EQ(r.chains.size(), 1u);
    EXPECT_EQ(r.loops, static_cast<std::int64_t>(lf) + 1);
    EXPECT_EQ(r.f_sf_per_chain, 4.0);  // the repeats add nothing
  }
}

TEST(ForceChainWalk, StopsAtFirstLoopAboveLoopFactorTimesChains) {
  // Three dead-end arms: at most three chains.  The last walk before the
  // stop can never be a new chain, so q = floor(loop_factor * M) + 1 always.
  const Network n = arms({1, 2, 3});
  const ForceChainResult r = find_force_chains(n.contacts, params_for(0));
  EXPECT_EQ(r.n_unique, 3u);
  EXPECT_EQ(r.loops, 16);
  int all_found = 0;
  for (std::uint64_t seed = 1; seed <= 200; seed++)
    for (double lf : {1.0, 2.5, 5.0}) {
      ForceChainParams p = params_for(0);
      p.seed = seed;
      p.loop_factor = lf;
      const ForceChainResult s = find_force_chains(n.contacts, p);
      ASSERT_GE(s.n_unique, 1u);
      ASSERT_LE(s.n_unique, 3u);
      EXPECT_EQ(s.loops, static_cast<std::int64_t>(std::floor(lf * static_cast<double>(s.n_unique))) + 1);
      all_found += (lf == 5.0 && s.n_unique == 3);
    }
  EXPECT_GE(all_found, 190);  // P(miss one of three | lf = 5) ~ 1.5%
}

TEST(ForceChainWalk, MaxLoopsCapsTheLoop) {
  ForceChainParams p = params_for(0);
  p.max_loops = 2;
  const ForceChainResult r = find_force_chains(arms({1, 2, 3}).contacts, p);
  EXPECT_EQ(r.loops, 2);
  EXPECT_TRUE(r.hit_max_loops);
  p.max_loops = 100;  // the rule stops first
  const ForceChainResult s = find_force_chains(arms({1, 2, 3}).contacts, p);
  EXPECT_EQ(s.loops, 16);
  EXPECT_FALSE(s.hit_max_loops);
}

TEST(ForceChainWalk, ContactExactlyAtThresholdIsWeak) {
  // magnitudes 1, 2, 3: mean 2, threshold 0.5 * 2 = 1 = |F| of the intruder's contact
  const double d = std::ldexp(1.0, -20);  // exact in binary
  auto network = [](double m0, double m1, double m2) {
    return std::vector<Contact>{make_contact(0, 1, {1, 0, 0}, {m0, 0, 0}),
                                make_contact(1, 2, {1, 0, 0}, {m1, 0, 0}),
                                make_contact(5, 6, {1, 0, 0}, {0, 0, m2})};
  };
  const ForceChainResult at = find_force_chains(network(1.0, 2.0, 3.0), params_for(0));
  EXPECT_EQ(at.strong_threshold, 1.0);
  EXPECT_EQ(at.n_strong, 2u);
  EXPECT_EQ(at.n_unique, 0u);
  EXPECT_EQ(at.loops, 1);
  // 1 + 2^-20 with the mean kept at exactly 2 (the third contact gives it back)
  const ForceChainResult above = find_force_chains(network(1.0 + d, 2.0, 3.0 - d), params_for(0));
  EXPECT_EQ(above.strong_threshold, 1.0);
  EXPECT_EQ(above.n_strong, 3u);
  ASSERT_EQ(above.n_unique, 1u);
  EXPECT_EQ(above.chains[0].ids, ids({0, 1, 2}));
  // the threshold factor is a parameter: f = 0.75 -> 1.5, the second contact stays strong
  ForceChainParams p = params_for(0);
  p.strong_factor = 0.75;
  const ForceChainResult f75 = find_force_chains(network(1.0 + d, 2.0, 3.0 - d), p);
  EXPECT_EQ(f75.strong_threshold, 1.5);
  EXPECT_EQ(f75.n_unique, 0u);  // the intruder's contact is now weak
}

TEST(ForceChainWalk, WeakContactEndsTheChain) {
  // a straight line whose fourth contact is weak: the chain stops before it
  Network n = arms({6});
  n.contacts[3].force[0] = 0.1;  // mean = 5.1 / 6, threshold 0.425
  const ForceChainResult r = find_force_chains(n.contacts, params_for(0));
  ASSERT_EQ(r.n_unique, 1u);
  EXPECT_EQ(r.chains[0].ids, ids({0, 1, 2, 3}));
  EXPECT_EQ(r.n_short, 1u);
}

TEST(ForceChainWalk, ChainCrossesPeriodicBoundary) {
  // periodic in x with L = 10: intruder at x = 9.5, then 0.5, 1.5, 2.5
  const double box[3] = {10.0, 10.0, 10.0};
  const bool periodic[3] = {true, false, false};
  const double x[4][3] = {{9.5, 5, 5}, {0.5, 5, 5}, {1.5, 5, 5}, {2.5, 5, 5}};
  std::vector<Contact> contacts;
  for (int i = 0; i < 3; i++) {
    Contact c;
    c.id1 = 100 + i;
    c.id2 = 101 + i;
    minimum_image(x[i], x[i + 1], box, periodic, c.branch);
    c.force[0] = 2.0;
    contacts.push_back(c);
  }
  EXPECT_EQ(contacts[0].branch[0], 1.0);  // not -9
  EXPECT_EQ(contacts[0].branch[1], 0.0);
  const ForceChainResult r = find_force_chains(contacts, params_for(100));
  ASSERT_EQ(r.n_unique, 1u);
  EXPECT_EQ(r.chains[0].ids, ids({100, 101, 102, 103}));
  // without the wrap the first contact points back (-9, 0, 0) and the chain stops
  const bool none[3] = {false, false, false};
  minimum_image(x[0], x[1], box, none, contacts[0].branch);
  EXPECT_EQ(contacts[0].branch[0], -9.0);
  EXPECT_EQ(find_force_chains(contacts, params_for(100)).chains.at(0).size(), 1u);
}

TEST(ForceChainWalk, MinimumImage) {
  const double box[3] = {4.0, 2.0, 8.0};
  const bool periodic[3] = {true, true, false};
  double b[3];
  const double xi[3] = {0.1, 1.9, 0.5};
  const double xj[3] = {3.9, 0.1, 7.5};
  minimum_image(xi, xj, box, periodic, b);
  EXPECT_NEAR(b[0], -0.2, 1e-15);
  EXPECT_NEAR(b[1], 0.2, 1e-15);
  EXPECT_EQ(b[2], 7.0);  // not periodic: unchanged
  // several box lengths away, and exactly half a box (antisymmetric)
  const double far[3] = {0.0, 0.0, 0.0}, far_j[3] = {9.0, 1.0, 0.0};
  minimum_image(far, far_j, box, periodic, b);
  EXPECT_EQ(b[0], 1.0);
  EXPECT_EQ(b[1], -1.0);
  minimum_image(far_j, far, box, periodic, b);
  EXPECT_EQ(b[0], -1.0);
  EXPECT_EQ(b[1], 1.0);
}

TEST(ForceChainWalk, ResultDoesNotDependOnContactOrderOrOrientation) {
  const Network n = disordered(42);
  ForceChainParams p = params_for(kDisorderedIntruder);
  const ForceChainResult ref = find_force_chains(n.contacts, p);
  ASSERT_GE(ref.n_unique, 5u);  // a network that branches
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 10; trial++) {
    std::vector<std::size_t> perm(n.contacts.size());
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng);
    std::vector<Contact> shuffled;
    for (std::size_t k : perm) {
      Contact c = n.contacts[k];
      if (rng() & 1) {  // the same contact seen from its other grain
        std::swap(c.id1, c.id2);
        for (int d = 0; d < 3; d++) {
          c.branch[d] = -c.branch[d];
          c.force[d] = -c.force[d];
        }
      }
      shuffled.push_back(c);
    }
    const ForceChainResult r = find_force_chains(shuffled, p);
    ASSERT_EQ(r.n_unique, ref.n_unique);
    EXPECT_EQ(r.loops, ref.loops);
    EXPECT_EQ(r.mean_force, ref.mean_force);  // bit-identical
    EXPECT_EQ(r.strong_threshold, ref.strong_threshold);
    EXPECT_EQ(r.f_sf_union, ref.f_sf_union);
    EXPECT_EQ(r.f_sf_per_chain, ref.f_sf_per_chain);
    for (std::size_t c = 0; c < r.n_unique; c++) {
      EXPECT_EQ(r.chains[c].ids, ref.chains[c].ids);
      for (std::size_t s = 0; s < r.chains[c].size(); s++) {
        EXPECT_EQ(perm[r.chains[c].contact[s]], ref.chains[c].contact[s]);
        EXPECT_EQ(r.chains[c].force[s], ref.chains[c].force[s]);
      }
    }
  }
}

TEST(ForceChainWalk, SparseIdsGiveTheSameChainsAsDenseIds) {
  // ids 1..216 (direct table) versus id * 10^12 (sorted lookup)
  const Network n = disordered(43);
  std::vector<Contact> sparse = n.contacts;
  const std::int64_t scale = 1000000000000;
  for (Contact &c : sparse) {
    c.id1 *= scale;
    c.id2 *= scale;
  }
  const ForceChainResult dense = find_force_chains(n.contacts, params_for(kDisorderedIntruder));
  const ForceChainResult wide = find_force_chains(sparse, params_for(kDisorderedIntruder * scale));
  ASSERT_EQ(dense.n_unique, wide.n_unique);
  ASSERT_GE(dense.n_unique, 5u);
  EXPECT_EQ(dense.loops, wide.loops);
  for (std::size_t c = 0; c < dense.n_unique; c++)
    for (std::size_t k = 0; k < dense.chains[c].ids.size(); k++)
      EXPECT_EQ(dense.chains[c].ids[k] * scale, wide.chains[c].ids[k]);
}

TEST(ForceChainWalk, ChainsAreSimplePaths) {
  const Network n = disordered(44);
  ForceChainParams p = params_for(kDisorderedIntruder);
  p.theta_deg = 180.0;  // any turn: only the no-revisit rule ends a walk early
  p.max_loops = 500;
  const ForceChainResult r = find_force_chains(n.contacts, p);
  ASSERT_GE(r.n_unique, 100u);
  for (const ForceChain &c : r.chains) {
    std::vector<std::int64_t> s = c.ids;
    std::sort(s.begin(), s.end());
    EXPECT_EQ(std::adjacent_find(s.begin(), s.end()), s.end());
    EXPECT_EQ(c.ids.size(), c.size() + 1);
    EXPECT_EQ(c.force.size(), c.size());
  }
  // a square ring with theta = 90: round the ring, and the intruder is not re-entered
  Network ring;
  ring.pos = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  ring.add(0, 1);
  ring.add(1, 2);
  ring.add(2, 3);
  ring.add(3, 0);
  ForceChainParams q = params_for(0);
  q.theta_deg = 90.0;
  const ForceChainResult rr = find_force_chains(ring.contacts, q);
  EXPECT_EQ(sorted_ids(rr), (std::vector<std::vector<std::int64_t>>{{0, 1, 2, 3}, {0, 3, 2, 1}}));
}

TEST(ForceChainWalk, ShortLongAndUnderClasses) {
  // arms of 1, 2, 3, 5, 6 and 7 contacts: two under, two short, two long
  ForceChainParams p = params_for(0);
  p.loop_factor = 50.0;  // find all six arms
  const ForceChainResult r = find_force_chains(arms({1, 2, 3, 5, 6, 7}).contacts, p);
  ASSERT_EQ(r.n_unique, 6u);
  EXPECT_EQ(r.n_under, 2u);
  EXPECT_EQ(r.n_short, 2u);
  EXPECT_EQ(r.n_long, 2u);
  EXPECT_EQ(r.mean_length, 24.0 / 6.0);
  EXPECT_EQ(r.loops, 301);
  // bounds are parameters: short 2..3, long 4+
  p.short_min = 2;
  p.long_min = 4;
  const ForceChainResult s = find_force_chains(arms({1, 2, 3, 5, 6, 7}).contacts, p);
  EXPECT_EQ(s.n_under, 1u);
  EXPECT_EQ(s.n_short, 2u);
  EXPECT_EQ(s.n_long, 3u);
  EXPECT_EQ(classify_chain(2, params_for(0)), ChainClass::Under);
  EXPECT_EQ(classify_chain(3, params_for(0)), ChainClass::Short);
  EXPECT_EQ(classify_chain(5, params_for(0)), ChainClass::Short);
  EXPECT_EQ(classify_chain(6, params_for(0)), ChainClass::Long);
}

TEST(ForceChainWalk, UnionAndPerChainForceSums) {
  // fork: contact (0,1) F = (4,1,0) is shared by the chains 0-1-2 and 0-1-3;
  // (1,2) F = (2,1,0); (3,1) is given from grain 3: F by 3 on 1 = (-2,1,0),
  // so walked 1 -> 3 it is (2,-1,0).
  Network n = fork_network();
  n.contacts[0] = make_contact(0, 1, {1, 0, 0}, {4, 1, 0});
  n.contacts[1] = make_contact(1, 2, {n.pos[2].x - 1, n.pos[2].y, 0}, {2, 1, 0});
  n.contacts[2] = make_contact(3, 1, {1 - n.pos[3].x, -n.pos[3].y, 0}, {-2, 1, 0});
  ForceChainParams p = params_for(0);
  const ForceChainResult r = find_force_chains(n.contacts, p);
  ASSERT_EQ(r.n_unique, 2u);
  EXPECT_EQ(r.n_strong, 3u);  // sqrt 17, sqrt 5, sqrt 5 > 0.5 * mean
  EXPECT_EQ(r.f_sf_per_chain, (4.0 + 2.0) + (4.0 + 2.0));  // Eq. 5: 12
  EXPECT_EQ(r.f_sf_union, 4.0 + 2.0 + 2.0);                // 8
  for (const ForceChain &c : r.chains) {
    EXPECT_EQ(c.force[0], (std::array<double, 3>{4, 1, 0}));
    if (c.ids.back() == 3) {
      EXPECT_EQ(c.contact[1], 2u);
      EXPECT_EQ(c.force[1], (std::array<double, 3>{2, -1, 0}));  // negated input
    } else {
      EXPECT_EQ(c.force[1], (std::array<double, 3>{2, 1, 0}));
    }
  }
  p.axis = 1;
  const ForceChainResult y = find_force_chains(n.contacts, p);
  EXPECT_EQ(y.f_sf_per_chain, (1.0 + 1.0) + (1.0 - 1.0));  // 2
  EXPECT_EQ(y.f_sf_union, 1.0 + 1.0 - 1.0);                // 1
}

TEST(ForceChainWalk, NoStrongContactGivesZeroChainsAfterOneLoop) {
  // intruder 9 has no contact at all
  const ForceChainResult none = find_force_chains(arms({3}).contacts, params_for(9));
  EXPECT_EQ(none.n_unique, 0u);
  EXPECT_EQ(none.loops, 1);
  EXPECT_EQ(none.mean_length, 0.0);
  EXPECT_EQ(none.f_sf_per_chain, 0.0);
  // intruder 0 has only a weak contact
  std::vector<Contact> weak = {make_contact(0, 1, {1, 0, 0}, {0.1, 0, 0}),
                               make_contact(1, 2, {1, 0, 0}, {5, 0, 0})};
  const ForceChainResult w = find_force_chains(weak, params_for(0));
  EXPECT_EQ(w.n_unique, 0u);
  EXPECT_EQ(w.loops, 1);
  EXPECT_EQ(w.n_strong, 1u);
  // no contact at all, and all forces zero
  const ForceChainResult empty = find_force_chains(std::vector<Contact>{}, params_for(0));
  EXPECT_EQ(empty.loops, 1);
  EXPECT_EQ(empty.strong_threshold, 0.0);
  std::vector<Contact> zero = {make_contact(0, 1, {1, 0, 0}, {0, 0, 0})};
  const ForceChainResult z = find_force_chains(zero, params_for(0));
  EXPECT_EQ(z.n_strong, 0u);  // 0 > 0 is false
  EXPECT_EQ(z.n_unique, 0u);
  EXPECT_EQ(z.loops, 1);
}

TEST(ForceChainWalk, InvalidInputThrows) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Contact> good = fork_network().contacts;
  auto with_params = [&](void (*edit)(ForceChainParams &), const std::string &needle) {
    ForceChainParams p = params_for(0);
    edit(p);
    expect_invalid([&] { find_force_chains(good, p); }, needle);
  };
  with_params([](ForceChainParams &p) { p.theta_deg = 0.0; }, "theta = 0 ");
  with_params([](ForceChainParams &p) { p.theta_deg = -10.0; }, "theta = -10 ");
  with_params([](ForceChainParams &p) { p.theta_deg = 180.5; }, "theta = 180.5 ");
  with_params([](ForceChainParams &p) { p.theta_deg = std::nan(""); }, "theta = nan");
  with_params([](ForceChainParams &p) { p.strong_factor = -0.1; }, "strong_factor f = -0.1 ");
  with_params([](ForceChainParams &p) { p.strong_factor = HUGE_VAL; }, "strong_factor f = inf");
  with_params([](ForceChainParams &p) { p.loop_factor = 0.99; }, "loop_factor = 0.99 ");
  with_params([](ForceChainParams &p) { p.short_min = 0; }, "short_min = 0 ");
  with_params([](ForceChainParams &p) { p.long_min = 2; }, "long_min = 2 ");
  with_params([](ForceChainParams &p) { p.axis = 3; }, "axis = 3 ");
  with_params([](ForceChainParams &p) { p.max_loops = -1; }, "max_loops = -1 ");

  auto with_contact = [&](std::size_t i, void (*edit)(Contact &), const std::string &needle) {
    std::vector<Contact> c = good;
    edit(c[i]);
    expect_invalid([&] { find_force_chains(c, params_for(0)); }, needle);
  };
  with_contact(1, [](Contact &c) { c.id2 = c.id1; }, "contact 1 (ids 1, 1) joins grain 1 to itself");
  with_contact(2, [](Contact &c) { c.branch[1] = std::nan(""); }, "contact 2 (ids 1, 3) has branch vector y = nan");
  with_contact(0, [](Contact &c) { c.branch[2] = -HUGE_VAL; }, "branch vector z = -inf");
  with_contact(0, [](Contact &c) { c.force[0] = HUGE_VAL; }, "contact 0 (ids 0, 1) has force x = inf");
  with_contact(2, [](Contact &c) { c.force[2] = std::nan(""); }, "force z = nan");
  with_contact(1, [](Contact &c) { c.branch[0] = c.branch[1] = c.branch[2] = 0.0; },
               "contact 1 (ids 1, 2) has a zero-length branch vector");
  // the same pair twice, in either orientation
  std::vector<Contact> twice = good;
  twice.push_back(make_contact(2, 1, {-1, 0, 0}, {1, 0, 0}));
  expect_invalid([&] { find_force_chains(twice, params_for(0)); },
                 "contacts 1 and 3 both join grains 1 and 2");
  expect_invalid([&] { find_force_chains(nullptr, 3, params_for(0)); }, "null contact array");

  const double box[3] = {1, 1, 1}, bad_box[3] = {1, 0, 1}, x0[3] = {0, 0, 0};
  const double xn[3] = {0, nan, 0}, xi[3] = {inf, 0, 0};
  const bool per[3] = {true, true, true};
  double b[3];
  expect_invalid([&] { minimum_image(x0, x0, bad_box, per, b); }, "box length y = 0 ");
  expect_invalid([&] { minimum_image(x0, xn, box, per, b); }, "non-finite position y");
  expect_invalid([&] { minimum_image(xi, x0, box, per, b); }, "non-finite position x (inf, 0)");
  std::mt19937_64 rng(1);
  expect_invalid([&] { pick_uniform(rng, 0); }, "k = 0");
}

TEST(PickUniform, IsLemireMultiplyShiftOnTheUpper32Bits) {
  // k = 2^m: no rejection is possible, the index is the top m bits of a draw
  std::mt19937_64 a(10007), b(10007);
  for (int i = 0; i < 1000; i++) EXPECT_EQ(pick_uniform(a, 8), b() >> 61);
  // k = 3: index = (x * 3) >> 32 with x = draw >> 32, unless (x * 3) mod 2^32 < 2^32 mod 3 = 1
  std::mt19937_64 c(10007), d(10007);
  for (int i = 0; i < 1000; i++) {
    std::uint64_t m;
    do m = (d() >> 32) * 3; while (static_cast<std::uint32_t>(m) < 1u);
    EXPECT_EQ(pick_uniform(c, 3), m >> 32);
  }
  // k = 2^31 + 1: 2^32 mod k = 2^31 - 1, so about half of the draws are rejected
  const std::uint32_t big = (1u << 31) + 1;
  std::mt19937_64 e(5), g(5);
  int rejected = 0;
  for (int i = 0; i < 1000; i++) {
    std::uint64_t m;
    for (;;) {
      m = (g() >> 32) * big;
      if (static_cast<std::uint32_t>(m) >= (1u << 31) - 1) break;
      rejected++;
    }
    EXPECT_EQ(pick_uniform(e, big), m >> 32);
  }
  EXPECT_NEAR(rejected, 1000, 200);  // geometric: mean 1000 * (2^31 - 1) / (2^31 + 1)
  // k = 1 is always 0
  for (int i = 0; i < 100; i++) EXPECT_EQ(pick_uniform(e, 1), 0u);
  // uniform: 600000 picks among 6, each count within 5 sigma of 100000
  std::vector<int> count(6, 0);
  std::mt19937_64 f(10007);
  for (int i = 0; i < 600000; i++) count[pick_uniform(f, 6)]++;
  for (int n : count) EXPECT_NEAR(n, 100000, 5 * std::sqrt(600000 * (1.0 / 6) * (5.0 / 6)));
}

// A workspace carried from call to call (as compute force/chains does) must
// not leak anything from one call into the next: networks of different
// sizes, dense and sparse ids, an intruder without contacts and invalid
// inputs in between (one rejected before, one during the graph build) all
// give the fresh call's result, bit for bit.
TEST(ForceChainWalk, ReusedWorkspaceGivesTheFreshResult) {
  const auto same = [](const ForceChainResult &a, const ForceChainResult &b) {
    ASSERT_EQ(a.n_unique, b.n_unique);
    EXPECT_EQ(a.loops, b.loops);
    EXPECT_EQ(a.n_short, b.n_short);
    EXPECT_EQ(a.n_long, b.n_long);
    EXPECT_EQ(a.n_strong, b.n_strong);
    EXPECT_EQ(a.mean_force, b.mean_force);
    EXPECT_EQ(a.f_sf_union, b.f_sf_union);
    EXPECT_EQ(a.f_sf_per_chain, b.f_sf_per_chain);
    for (std::size_t c = 0; c < a.n_unique; c++) {
      EXPECT_EQ(a.chains[c].ids, b.chains[c].ids);
      EXPECT_EQ(a.chains[c].contact, b.chains[c].contact);
    }
  };
  const Network big = disordered(45), small = disordered(46);
  std::vector<Contact> half(small.contacts.begin(),
                            small.contacts.begin() + small.contacts.size() / 2);
  std::vector<Contact> sparse = big.contacts;
  for (Contact &c : sparse) {
    c.id1 *= 1000003;
    c.id2 *= 1000003;
  }
  std::vector<Contact> bad_input = small.contacts;
  bad_input[3].force[1] = std::numeric_limits<double>::quiet_NaN();
  std::vector<Contact> twice = big.contacts;  // throws half-way through the graph build
  twice.push_back(big.contacts[big.contacts.size() / 2]);

  ForceChainWorkspace ws;
  const ForceChainParams p = params_for(kDisorderedIntruder);
  ForceChainParams ps = p;
  ps.intruder_id = kDisorderedIntruder * 1000003;
  for (int round = 0; round < 2; round++) {
    const ForceChainResult rb = find_force_chains(big.contacts.data(), big.contacts.size(), p, ws);
    ASSERT_GE(rb.n_unique, 5u);
    same(rb, find_force_chains(big.contacts, p));
    same(find_force_chains(half.data(), half.size(), p, ws), find_force_chains(half, p));
    EXPECT_THROW(find_force_chains(bad_input.data(), bad_input.size(), p, ws),
                 std::invalid_argument);
    EXPECT_THROW(find_force_chains(twice.data(), twice.size(), p, ws), std::invalid_argument);
    same(find_force_chains(sparse.data(), sparse.size(), ps, ws), find_force_chains(sparse, ps));
    const ForceChainResult none = find_force_chains(small.contacts.data(), small.contacts.size(),
                                                    params_for(1 << 20), ws);
    EXPECT_EQ(none.n_unique, 0u);
    EXPECT_EQ(none.loops, 1);
    same(find_force_chains(small.contacts.data(), small.contacts.size(), p, ws),
         find_force_chains(small.contacts, p));
  }
  EXPECT_GT(ws.bytes(), big.contacts.size() * sizeof(double));  // it kept its buffers
}

// ------------------------------------------------------------------ ExactSum

namespace {

// Merge partial sums as MPI_Allreduce(MPI_SUM) does: limb by limb, after
// each partial sum was normalized.
ExactSum merged_by_limbs(std::vector<ExactSum> parts) {
  ExactSum total;
  for (ExactSum &s : parts) {
    s.normalize();
    for (int k = 0; k < ExactSum::kLimbs; k++) total.limb[k] += s.limb[k];
  }
  return total;
}

}  // namespace

// Terms that are integer multiples of 2^-30 below 2^8: their exact sum is an
// integer count of 2^-30 that uint64 holds, and a double holds it exactly
// (< 2^53 units).  Every order and every split into partial sums (merged
// with add() or limb by limb) gives that exact value.
TEST(ExactSum, IsExactAndIndependentOfOrderAndSplit) {
  std::mt19937_64 rng(10007);
  std::vector<double> terms;
  std::uint64_t units = 0;
  for (int k = 0; k < 20000; k++) {
    const std::uint64_t u = rng() >> 26;  // < 2^38 units of 2^-30
    units += u;
    terms.push_back(std::ldexp(static_cast<double>(u), -30));
  }
  ASSERT_LT(units, std::uint64_t{1} << 53);
  const double exact = std::ldexp(static_cast<double>(units), -30);
  double naive_min = 1e300, naive_max = 0;
  for (int trial = 0; trial < 5; trial++) {
    std::shuffle(terms.begin(), terms.end(), rng);
    ExactSum one;
    double naive = 0;
    for (double t : terms) {
      one.add(t);
      naive += t;
    }
    naive_min = std::min(naive_min, naive);
    naive_max = std::max(naive_max, naive);
    EXPECT_EQ(one.value(), exact);
    std::vector<ExactSum> parts(1 + trial * 3);
    for (double t : terms) parts[rng() % parts.size()].add(t);
    EXPECT_EQ(merged_by_limbs(parts).value(), exact);
    ExactSum joined;
    for (const ExactSum &s : parts) joined.add(s);
    EXPECT_EQ(joined.value(), exact);
  }
  RecordProperty("naive_spread", std::to_string(naive_max - naive_min));
}

// Plain double summation loses every 1 added to 1e16 (ulp 2); the exact sum
// keeps them; extreme and subnormal terms are handled; bad terms are refused.
TEST(ExactSum, KeepsWhatDoubleSummationLosesAndRefusesBadTerms) {
  ExactSum s;
  double naive = 1e16;
  s.add(1e16);
  for (int k = 0; k < 1000; k++) {
    s.add(1.0);
    naive += 1.0;
  }
  EXPECT_EQ(naive, 1e16);
  EXPECT_EQ(s.value(), 1e16 + 1000.0);

  ExactSum tiny;
  for (int k = 0; k < 4; k++) tiny.add(std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(tiny.value(), 4 * std::numeric_limits<double>::denorm_min());
  ExactSum wide;
  wide.add(1e300);
  wide.add(1e-300);
  wide.add(std::numeric_limits<double>::max());
  EXPECT_EQ(wide.value(), std::numeric_limits<double>::max() + 1e300);
  ExactSum zero;
  zero.add(0.0);
  EXPECT_EQ(zero.value(), 0.0);

  ExactSum bad;
  expect_invalid([&] { bad.add(-1.0); }, "-1");
  expect_invalid([&] { bad.add(std::numeric_limits<double>::quiet_NaN()); }, "nan");
  expect_invalid([&] { bad.add(std::numeric_limits<double>::infinity()); }, "inf");
}

// --------------------------------------- distributed walk (StrongFrontier)

namespace {

// A jittered simple-cubic lattice of m^3 grains with axis neighbours only
// (coordination 6, like a granular bed's ~5), exponential force magnitudes:
// chains run roughly along the axes and the cone-reachable set is a small
// part of the strong network.  Intruder at the centre.
Network lattice(int m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.12, 0.12);
  std::exponential_distribution<double> mag(1.0);
  Network n;
  n.pos.push_back({0, 0, 0});  // id 0 unused
  for (int k = 0; k < m; k++)
    for (int j = 0; j < m; j++)
      for (int i = 0; i < m; i++) n.pos.push_back({i + jitter(rng), j + jitter(rng), k + jitter(rng)});
  auto id = [m](int i, int j, int k) { return static_cast<std::int64_t>(1 + i + m * j + m * m * k); };
  for (int k = 0; k < m; k++)
    for (int j = 0; j < m; j++)
      for (int i = 0; i < m; i++) {
        if (i + 1 < m) n.add(id(i, j, k), id(i + 1, j, k), mag(rng));
        if (j + 1 < m) n.add(id(i, j, k), id(i, j + 1, k), mag(rng));
        if (k + 1 < m) n.add(id(i, j, k), id(i, j, k + 1), mag(rng));
      }
  return n;
}

struct Distributed {
  ForceChainResult result;
  std::size_t gathered = 0;  // contacts the walk read
  int rounds = 0;
};

// What compute force/chains does on `ranks` ranks: exact partial sums merged
// limb by limb, strong filter per rank, rounds of StrongFrontier (with each
// rank's look ahead when `ahead`), the walk on the gathered contacts. Each
// contact is owned by a random rank, or with `slabs` by the rank of its first
// grain's x (the lattice cut into `ranks` slabs, as a domain decomposition).
Distributed distributed(const std::vector<Contact> &all, const ForceChainParams &p, int ranks,
                        std::uint64_t seed, bool ahead = true, const Network *slabs = nullptr,
                        double x_extent = 1.0) {
  std::mt19937_64 rng(seed);
  std::vector<std::vector<Contact>> owned(ranks);
  for (const Contact &c : all) {
    int r = static_cast<int>(rng() % ranks);
    if (slabs) {
      const double x = slabs->pos[c.id1].x / x_extent;
      r = std::min(ranks - 1, std::max(0, static_cast<int>(x * ranks)));
    }
    owned[r].push_back(c);
  }
  std::vector<ExactSum> parts(ranks);
  for (int r = 0; r < ranks; r++)
    for (const Contact &c : owned[r]) parts[r].add(force_magnitude(c));
  const double mean = merged_by_limbs(parts).value() / static_cast<double>(all.size());
  std::vector<std::vector<Contact>> strong(ranks);
  std::vector<std::vector<char>> sent(ranks);
  std::size_t n_strong = 0;
  for (int r = 0; r < ranks; r++) {
    for (const Contact &c : owned[r])
      if (force_magnitude(c) > p.strong_factor * mean) strong[r].push_back(c);
    sent[r].assign(strong[r].size(), 0);
    n_strong += strong[r].size();
  }
  StrongFrontier f, scratch;
  f.reset(p.intruder_id, p.theta_deg);
  Distributed d;
  std::vector<std::int64_t> done;
  for (;;) {
    const std::vector<std::int64_t> req = f.next();
    if (req.empty()) break;
    d.rounds++;
    std::vector<Contact> round;  // every rank's block of the round, in rank order
    for (int r = 0; r < ranks; r++) {
      std::vector<Contact> send;
      auto share_own = [&](std::int64_t id) {
        for (std::size_t k = 0; k < strong[r].size(); k++)
          if (!sent[r][k] && (strong[r][k].id1 == id || strong[r][k].id2 == id)) {
            sent[r][k] = 1;
            send.push_back(strong[r][k]);
          }
      };
      for (const std::int64_t id : req) share_own(id);
      if (ahead) look_ahead(scratch, f, p.intruder_id, p.theta_deg, done, req, send, share_own);
      round.insert(round.end(), send.begin(), send.end());
    }
    for (const Contact &c : round) f.add(c);
    for (const std::int64_t id : req) {
      f.expanded(id);
      done.push_back(id);
    }
  }
  ForceChainWorkspace ws;
  d.gathered = f.contacts().size();
  d.result = find_force_chains_strong(f.contacts().data(), f.contacts().size(), p, mean, n_strong, ws);
  return d;
}

void expect_same_chains(const ForceChainResult &r, const ForceChainResult &ref) {
  ASSERT_EQ(r.n_unique, ref.n_unique);
  EXPECT_EQ(r.loops, ref.loops);
  EXPECT_EQ(r.n_short, ref.n_short);
  EXPECT_EQ(r.n_long, ref.n_long);
  EXPECT_EQ(r.n_under, ref.n_under);
  EXPECT_EQ(r.n_strong, ref.n_strong);
  EXPECT_EQ(r.mean_force, ref.mean_force);  // bit-identical
  EXPECT_EQ(r.strong_threshold, ref.strong_threshold);
  EXPECT_EQ(r.mean_length, ref.mean_length);
  EXPECT_EQ(r.f_sf_union, ref.f_sf_union);
  EXPECT_EQ(r.f_sf_per_chain, ref.f_sf_per_chain);
  for (std::size_t c = 0; c < r.n_unique; c++) {
    EXPECT_EQ(r.chains[c].ids, ref.chains[c].ids) << "chain " << c;
    EXPECT_EQ(r.chains[c].force, ref.chains[c].force) << "chain " << c;
  }
}

}  // namespace

// The distributed evaluation (partial exact sums, strong contacts of the
// reachable grains gathered in rounds) finds the serial walk's chains bit for
// bit, on 1, 2, 4 and 16 "ranks", with the default rules and with f = 1
// (strong = above the mean), theta = 60 and 180 (no angle test: the
// reachable set is the intruder's whole strong cluster; the loop is capped by
// max_loops there), and gathers only a small part of the strong network on
// the big lattice.
TEST(StrongFrontier, DistributedWalkGivesTheSerialChains) {
  struct Case {
    double f, theta;
  };
  const Network big = lattice(20, 10009);
  const std::int64_t centre = 1 + 10 + 20 * 10 + 400 * 10;
  for (const Case cs : {Case{0.5, 45}, Case{1.0, 45}, Case{0.5, 60}, Case{0.5, 180}}) {
    const std::pair<const Network *, std::int64_t> nets[] = {{&big, centre},
                                                             {nullptr, kDisorderedIntruder}};
    for (const auto &net : nets) {
      const Network dis = disordered(42);
      const Network &n = net.first ? *net.first : dis;
      ForceChainParams p = params_for(net.second);
      p.strong_factor = cs.f;
      p.theta_deg = cs.theta;
      p.max_loops = 3000;  // wide turns on these networks give ever new chains: a cap, the same for both
      const ForceChainResult ref = find_force_chains(n.contacts, p);
      ASSERT_GE(ref.n_unique, 2u);
      for (int ranks : {1, 2, 4, 16}) {
        SCOPED_TRACE("f " + std::to_string(cs.f) + " theta " + std::to_string(cs.theta) + " ranks " +
                     std::to_string(ranks) + (net.first ? " lattice" : " disordered"));
        const Distributed d = distributed(n.contacts, p, ranks, 7 + ranks);
        expect_same_chains(d.result, ref);
        if (net.first && cs.theta == 45) {
          EXPECT_LT(d.gathered, ref.n_strong / 20);  // < 5 % of the strong network travels
          RecordProperty("lattice_gathered_f" + std::to_string(cs.f), std::to_string(d.gathered) + " of " +
                                                                        std::to_string(ref.n_strong));
        }
      }
    }
  }
}

// Each rank's look ahead (the grains its own contacts reach, shared in the
// same round) leaves the chains bit for bit those of the serial walk and of
// the level-by-level rounds, and cuts the rounds: on one rank the whole
// reachable set travels in the first round (a second finds nothing new); on
// the lattice cut into 2 and 4 slabs (a domain decomposition), fewer rounds
// than one per level; with random owners (the worst case: every grain's
// contacts on every rank) never more.
TEST(StrongFrontier, LookAheadKeepsTheChainsAndCutsTheRounds) {
  const Network big = lattice(20, 10009);
  const std::int64_t centre = 1 + 10 + 20 * 10 + 400 * 10;
  ForceChainParams p = params_for(centre);
  p.max_loops = 3000;
  const ForceChainResult ref = find_force_chains(big.contacts, p);
  ASSERT_GE(ref.n_unique, 2u);
  const Distributed levels = distributed(big.contacts, p, 1, 3, false);
  expect_same_chains(levels.result, ref);
  ASSERT_GE(levels.rounds, 4);  // the reachable set is several levels deep
  const Distributed one = distributed(big.contacts, p, 1, 3, true);
  expect_same_chains(one.result, ref);
  EXPECT_EQ(one.gathered, levels.gathered);
  EXPECT_EQ(one.rounds, 2);
  for (int ranks : {2, 4}) {
    SCOPED_TRACE(std::to_string(ranks) + " slabs");
    const Distributed slab = distributed(big.contacts, p, ranks, 3, true, &big, 20.0);
    const Distributed slab_levels = distributed(big.contacts, p, ranks, 3, false, &big, 20.0);
    expect_same_chains(slab.result, ref);
    expect_same_chains(slab_levels.result, ref);
    EXPECT_EQ(slab.gathered, levels.gathered);
    EXPECT_LT(slab.rounds, slab_levels.rounds);
    RecordProperty("rounds_" + std::to_string(ranks) + "_slabs",
                   std::to_string(slab.rounds) + " with look ahead, " + std::to_string(slab_levels.rounds) + " without");
    const Distributed random = distributed(big.contacts, p, ranks, 5, true);
    expect_same_chains(random.result, ref);
    EXPECT_LE(random.rounds, distributed(big.contacts, p, ranks, 5, false).rounds);
  }
}

// The walk on gathered contacts refuses a weak one and a strong count below
// the contacts given.
TEST(StrongFrontier, StrongWalkRefusesWeakContacts) {
  const Network n = fork_network();
  ForceChainWorkspace ws;
  ForceChainParams p = params_for(0);
  expect_invalid([&] { find_force_chains_strong(n.contacts.data(), 3, p, 4.0, 3, ws); },
                 "not above the strong threshold");
  expect_invalid([&] { find_force_chains_strong(n.contacts.data(), 3, p, 1.0, 2, ws); }, "n_strong = 2");
  const ForceChainResult r = find_force_chains_strong(n.contacts.data(), 3, p, 1.0, 3, ws);
  EXPECT_EQ(r.n_unique, 2u);
  EXPECT_EQ(r.n_strong, 3u);
  EXPECT_EQ(r.strong_threshold, 0.5);
}
