// compute force/chains on a real settled bed (the walk itself is tested on
// hand-built networks in test_force_chain_walk.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "atom.h"
#include "compute.h"
#include "lammps.h"
#include "liggghts_session.h"
#include "modify.h"

using intruder_test::Session;

namespace {

struct ChainPicture {
  double chains = 0, mean_length = 0, front_fraction = 0;
  size_t grains = 0;
};

// The chains' grains (intruder excluded) and the fraction of them in front of
// the intruder (x greater than its x, minimum image in the periodic box).
ChainPicture picture(Session &s, double box_x) {
  LAMMPS_NS::Compute *c = s.compute("ch");
  c->compute_vector();
  c->compute_local();
  LAMMPS_NS::Atom *a = s.lmp()->atom;
  const double xi = a->x[a->map(1)][0];
  std::set<int> ids;
  for (int r = 0; r < c->size_local_rows; r++)
    for (int col : {1, 2})
      if (static_cast<int>(c->array_local[r][col]) != 1) ids.insert(static_cast<int>(c->array_local[r][col]));
  size_t front = 0;
  for (int id : ids) {
    double dx = a->x[a->map(id)][0] - xi;
    dx -= box_x * std::round(dx / box_x);
    if (dx > 0) front++;
  }
  ChainPicture p;
  p.chains = c->vector[0];
  p.mean_length = c->vector[3];
  p.grains = ids.size();
  p.front_fraction = ids.empty() ? 0.0 : static_cast<double>(front) / ids.size();
  return p;
}

std::string sci(double v) {
  char b[32];
  snprintf(b, sizeof b, "%.3e", v);
  return b;
}

}  // namespace

// Fig. 5 of the paper: in the static bed the intruder is part of the force
// network and strong chains leave it on both sides; once it is dragged the
// strong chains lie mostly in front of it.
TEST(ForceChains, LieBothSidesAtRestAndInFrontDuringADrag) {
  intruder_test::settle_small_bed("small_bed_chains.bin");
  Session s("chains_bed");
  s.cmds(intruder_test::read_small_bed("small_bed_chains.bin", 2e-5, false));
  s.cmds({"compute ch all force/chains intruder intr", "thermo_style custom step c_ch[1]",
          "run 0"});
  const ChainPicture rest = picture(s, 0.06);
  s.cmds({"fix pull intr virtual/spring k 1000 velocity 0.5", "run 1000"});
  // average the front fraction over snapshots of the drag (every 100 steps,
  // the intruder moves ~1 mm between them)
  double front = 0.0, chains = 0.0;
  const int snapshots = 10;
  for (int k = 0; k < snapshots; k++) {
    s.cmd("run 100");
    const ChainPicture p = picture(s, 0.06);
    front += p.front_fraction / snapshots;
    chains += p.chains / snapshots;
  }
  RecordProperty("rest_chains", sci(rest.chains));
  RecordProperty("rest_front_fraction", sci(rest.front_fraction));
  RecordProperty("drag_chains_mean", sci(chains));
  RecordProperty("drag_front_fraction_mean", sci(front));
  ASSERT_GT(rest.chains, 1.0);
  EXPECT_GT(rest.front_fraction, 0.2);  // both sides
  EXPECT_LT(rest.front_fraction, 0.8);
  ASSERT_GT(chains, 1.0);
  EXPECT_GT(front, 0.6);  // mostly in front: a clear majority,
  EXPECT_GT(front, rest.front_fraction + 0.15);  // and clearly more than at rest
}
