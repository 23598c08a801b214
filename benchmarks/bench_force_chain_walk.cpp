// Micro-benchmark of the strong-force-chain walk (compute_force_chains/
// force_chain_walk.h) on synthetic contact networks, no LIGGGHTS needed.
//
// Networks of N grains of diameter d = 1 (units are irrelevant here):
//   fcc      FCC lattice, nearest-neighbour distance d, every coordinate
//            jittered uniformly by +-0.05 d; contacts between grains closer
//            than 1.05 d (coordination ~11).  Bonds meet at 0, 60, 90, ...
//            degrees, so with theta = 45 chains run along lattice lines.
//   poisson  N uniform random points at the density that gives a mean of 12
//            neighbours within 1.05 d; isotropic bond angles make the walk
//            branch (~1 continuation per step), a stress test of the loop.
// Force magnitudes are exponential (mean 1), as in granular force networks,
// directed along the branch vector; the contacts are shuffled and half of
// them given from their second grain, as an MPI gather would.  The intruder
// is the grain nearest the box centre.
//
// Each call of find_force_chains() is timed (wall clock, steady_clock); the
// table gives the median over the calls.  "graph ms" is the median of the
// same call with an absent intruder id (validation, graph build, threshold:
// everything but the walks).  "reused ms" is the median of the same call
// given one ForceChainWorkspace kept across the calls (what compute
// force/chains does); "fresh/reused" is the ratio of the two medians, the
// fresh and reused calls alternating.  "dist ms" is compute force/chains'
// distributed evaluation on one rank (exact sum, strong filter, per-grain
// index, StrongFrontier rounds, find_force_chains_strong on the reachable
// contacts; the program stops if its chains differ from the serial walk's),
// "rounds" its rounds and "walked" the contacts its walk read.
//
// Build and run:
//   g++ -std=c++17 -O2 -I compute_force_chains -o /tmp/bench_fcw
//       benchmarks/bench_force_chain_walk.cpp compute_force_chains/force_chain_walk.cpp
//   /tmp/bench_fcw [calls]     (calls per row, default 15)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "force_chain_walk.h"

using intruder::Contact;
using intruder::ForceChainParams;
using intruder::ForceChainResult;

namespace {

struct Bed {
  std::vector<std::array<double, 3>> x;
  double box[3] = {0, 0, 0};
  std::vector<Contact> contacts;
  std::int64_t intruder = 0;
};

// FCC lattice of exactly n = 4 nx ny nz sites, nearest-neighbour distance 1.
void fcc_sites(Bed &bed, int nx, int ny, int nz, double jitter, std::mt19937_64 &rng) {
  const double a = std::sqrt(2.0);  // cubic cell edge for nearest-neighbour distance 1
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::uniform_real_distribution<double> u(-jitter, jitter);
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++)
        for (const auto &b : basis)
          bed.x.push_back({(i + b[0]) * a + u(rng), (j + b[1]) * a + u(rng), (k + b[2]) * a + u(rng)});
  bed.box[0] = nx * a;
  bed.box[1] = ny * a;
  bed.box[2] = nz * a;
}

void poisson_sites(Bed &bed, std::size_t n, double coordination, std::mt19937_64 &rng) {
  // n (4/3) pi rc^3 / V = coordination with rc = 1.05; a box of aspect 3:5:2
  const double pi = 3.14159265358979323846, rc = 1.05;
  const double volume = static_cast<double>(n) * 4.0 / 3.0 * pi * rc * rc * rc / coordination;
  const double s = std::cbrt(volume / 30.0);
  bed.box[0] = 3 * s;
  bed.box[1] = 5 * s;
  bed.box[2] = 2 * s;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < n; i++)
    bed.x.push_back({u(rng) * bed.box[0], u(rng) * bed.box[1], u(rng) * bed.box[2]});
}

// Contacts closer than rc (cell list, non-periodic), exponential forces,
// shuffled order and random orientation; ids are 1..N in site order.
void make_contacts(Bed &bed, double rc, std::mt19937_64 &rng) {
  const std::size_t n = bed.x.size();
  int nc[3];
  for (int d = 0; d < 3; d++) nc[d] = std::max(1, static_cast<int>(bed.box[d] / rc));
  auto cell_of = [&](const std::array<double, 3> &p, int d) {
    return std::min(nc[d] - 1, std::max(0, static_cast<int>(p[d] / bed.box[d] * nc[d])));
  };
  std::vector<std::vector<std::size_t>> cells(static_cast<std::size_t>(nc[0]) * nc[1] * nc[2]);
  for (std::size_t i = 0; i < n; i++) {
    const std::size_t c = (static_cast<std::size_t>(cell_of(bed.x[i], 2)) * nc[1] + cell_of(bed.x[i], 1)) * nc[0] +
                          cell_of(bed.x[i], 0);
    cells[c].push_back(i);
  }
  std::exponential_distribution<double> magnitude(1.0);
  for (std::size_t i = 0; i < n; i++) {
    const int ci[3] = {cell_of(bed.x[i], 0), cell_of(bed.x[i], 1), cell_of(bed.x[i], 2)};
    for (int dz = -1; dz <= 1; dz++)
      for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
          const int cx = ci[0] + dx, cy = ci[1] + dy, cz = ci[2] + dz;
          if (cx < 0 || cy < 0 || cz < 0 || cx >= nc[0] || cy >= nc[1] || cz >= nc[2]) continue;
          for (const std::size_t j : cells[(static_cast<std::size_t>(cz) * nc[1] + cy) * nc[0] + cx]) {
            if (j <= i) continue;
            double b[3], r2 = 0;
            for (int d = 0; d < 3; d++) {
              b[d] = bed.x[j][d] - bed.x[i][d];
              r2 += b[d] * b[d];
            }
            if (r2 >= rc * rc) continue;
            const double f = magnitude(rng) / std::sqrt(r2);
            Contact c;
            c.id1 = static_cast<std::int64_t>(i) + 1;
            c.id2 = static_cast<std::int64_t>(j) + 1;
            for (int d = 0; d < 3; d++) {
              c.branch[d] = b[d];
              c.force[d] = f * b[d];
            }
            bed.contacts.push_back(c);
          }
        }
  }
  std::shuffle(bed.contacts.begin(), bed.contacts.end(), rng);
  for (Contact &c : bed.contacts)
    if (rng() & 1) {
      std::swap(c.id1, c.id2);
      for (int d = 0; d < 3; d++) {
        c.branch[d] = -c.branch[d];
        c.force[d] = -c.force[d];
      }
    }
  // intruder: the grain nearest the centre
  double best = 1e300;
  for (std::size_t i = 0; i < n; i++) {
    double r2 = 0;
    for (int d = 0; d < 3; d++) r2 += std::pow(bed.x[i][d] - 0.5 * bed.box[d], 2);
    if (r2 < best) {
      best = r2;
      bed.intruder = static_cast<std::int64_t>(i) + 1;
    }
  }
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

template <class F>
double median_ms(int calls, F &&f) {
  std::vector<double> t;
  for (int k = 0; k < calls; k++) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const auto t1 = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  return median(t);
}

void run(const char *kind, const Bed &bed, int calls) {
  ForceChainParams p;
  p.intruder_id = bed.intruder;
  ForceChainResult r;
  intruder::ForceChainWorkspace ws;
  std::vector<double> fresh, reused;
  for (int k = 0; k < calls; k++) {
    fresh.push_back(median_ms(1, [&] { r = intruder::find_force_chains(bed.contacts, p); }));
    reused.push_back(median_ms(1, [&] {
      r = intruder::find_force_chains(bed.contacts.data(), bed.contacts.size(), p, ws);
    }));
  }
  // the distributed evaluation of compute force/chains on one rank: exact sum
  // and count, strong filter, strong contacts indexed by grain, frontier
  // rounds, the walk on the reachable contacts
  intruder::StrongFrontier frontier;
  intruder::ForceChainWorkspace ws2;
  std::vector<std::size_t> strong, start, at;
  std::vector<char> sent;
  std::vector<std::int64_t> req;
  ForceChainResult d;
  int rounds = 0;
  const double dist_ms = median_ms(calls, [&] {
    intruder::ExactSum sum;
    for (const Contact &c : bed.contacts) sum.add(intruder::force_magnitude(c));
    const double mean = sum.value() / static_cast<double>(bed.contacts.size());
    strong.clear();
    for (std::size_t k = 0; k < bed.contacts.size(); k++)
      if (intruder::force_magnitude(bed.contacts[k]) > p.strong_factor * mean) strong.push_back(k);
    start.assign(bed.x.size() + 2, 0);
    for (const std::size_t k : strong) {
      start[bed.contacts[k].id1]++;
      start[bed.contacts[k].id2]++;
    }
    for (std::size_t v = 0; v + 1 < start.size(); v++) start[v + 1] += start[v];
    at.resize(2 * strong.size());
    for (std::size_t s = strong.size(); s-- > 0;) {
      at[--start[bed.contacts[strong[s]].id1]] = s;
      at[--start[bed.contacts[strong[s]].id2]] = s;
    }
    sent.assign(strong.size(), 0);
    frontier.reset(p.intruder_id, p.theta_deg);
    rounds = 0;
    for (;; rounds++) {
      req = frontier.next();
      if (req.empty()) break;
      for (const std::int64_t id : req)
        for (std::size_t e = start[id]; e < start[id + 1]; e++)
          if (!sent[at[e]]) {
            sent[at[e]] = 1;
            frontier.add(bed.contacts[strong[at[e]]]);
          }
      for (const std::int64_t id : req) frontier.expanded(id);
    }
    d = intruder::find_force_chains_strong(frontier.contacts().data(), frontier.contacts().size(), p,
                                           mean, strong.size(), ws2);
  });
  if (d.n_unique != r.n_unique || d.loops != r.loops || d.f_sf_union != r.f_sf_union) {
    std::fprintf(stderr, "distributed and serial walks differ on %s\n", kind);
    std::exit(1);
  }
  ForceChainParams absent = p;
  absent.intruder_id = -1;
  const double graph_ms = median_ms(calls, [&] { intruder::find_force_chains(bed.contacts, absent); });
  std::printf("| %-7s | %6zu | %8zu | %6zu | %6zu %5zu %5zu | %6.2f | %6lld | %9.2f | %8.2f | %9.2f | %12.3f | %7.2f | %6d | %6zu |\n",
              kind, bed.x.size(), bed.contacts.size(), r.n_unique, r.n_under, r.n_short, r.n_long,
              r.mean_length, static_cast<long long>(r.loops), median(fresh), graph_ms, median(reused),
              median(fresh) / median(reused), dist_ms, rounds, frontier.contacts().size());
}

}  // namespace

int main(int argc, char **argv) {
  const int calls = argc > 1 ? std::max(1, std::atoi(argv[1])) : 15;
  std::printf("find_force_chains: f = 0.5, theta = 45 deg, loop_factor = 5; median of %d calls\n\n",
              calls);
  std::printf("| network |      N | contacts | chains | under short  long | mean L |  loops | median ms | graph ms | reused ms | fresh/reused | dist ms | rounds | walked |\n");
  std::printf("|---------|--------|----------|--------|-------------------|--------|--------|-----------|----------|-----------|--------------|---------|--------|--------|\n");
  // FCC beds 15 x 25 x nz cells (4 sites each): 7 500, 15 000, 30 000 grains
  for (int nz : {5, 10, 20}) {
    std::mt19937_64 rng(10007 + nz);
    Bed bed;
    fcc_sites(bed, 15, 25, nz, 0.05, rng);
    make_contacts(bed, 1.05, rng);
    run("fcc", bed, calls);
  }
  for (std::size_t n : {7500u, 15000u, 30000u}) {
    std::mt19937_64 rng(20011 + n);
    Bed bed;
    poisson_sites(bed, n, 12.0, rng);
    make_contacts(bed, 1.05, rng);
    run("poisson", bed, calls);
  }
  return 0;
}
