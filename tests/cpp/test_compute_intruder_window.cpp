// compute intruder/window on systems whose answers are known.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "atom.h"
#include "compute.h"
#include "lammps.h"
#include "liggghts_session.h"
#include "modify.h"

using intruder_test::granular_preamble;
using intruder_test::Session;

namespace {

enum { PHI, FR, DEPTH, SURFACE, SPEED, VOLUME, SIGMA_ZZ, NGRAINS, SOLID };

std::string sci(double v) {
  char b[32];
  snprintf(b, sizeof b, "%.6e", v);
  return b;
}

}  // namespace

// Touching 10 mm spheres on a simple cubic lattice, 10 layers on the base.
// The window (6 x 6 diameters around the intruder, base to 3 diameters
// above it) has faces on lattice planes (through centres or half way
// between), where every sphere is cut symmetrically: phi = pi/6 exactly.
// The top layer's tops are at z = 0.1 m, so the intruder at z = 0.055 m is
// 0.045 m deep and, at 1 m/s, Fr = 1/sqrt(9.81 * 0.045).
TEST(IntruderWindow, SimpleCubicLatticeHasSolidFractionPiOverSix) {
  Session s("window_lattice");
  s.cmds(granular_preamble("p p f", 0, 0.2, 0, 0.2, 0, 0.2, 0.5));
  s.cmds({"lattice sc 0.01 origin 0.5 0.5 0.5", "region bed block 0 0.2 0 0.2 0 0.1 units box",
          "create_atoms 1 region bed", "set group all diameter 0.01 density 2650",
          "region ri sphere 0.105 0.105 0.055 0.001 units box", "group intr region ri",
          "fix grav all gravity 9.81 vector 0 0 -1", "velocity intr set 1.0 0 0",
          "compute win all intruder/window intruder intr", "thermo_style custom step c_win[1]",
          "timestep 1e-6", "run 0"});
  ASSERT_EQ(s.lmp()->atom->natoms, 4000);
  const auto w = s.compute_vector("win");
  RecordProperty("phi", sci(w[PHI]));
  EXPECT_NEAR(w[PHI], M_PI / 6, 1e-12);
  EXPECT_NEAR(w[VOLUME], 0.06 * 0.06 * 0.085, 1e-15);
  EXPECT_NEAR(w[SURFACE], 0.1, 1e-12);
  EXPECT_NEAR(w[DEPTH], 0.045, 1e-12);
  EXPECT_NEAR(w[SPEED], 1.0, 1e-15);
  EXPECT_NEAR(w[FR], 1.0 / std::sqrt(9.81 * 0.045), 1e-12);
  // 7 x 7 columns touch the window (the outer ones in half), 9 layers
  EXPECT_EQ(w[NGRAINS], 7 * 7 * 9);
}

// A settled bed around the intruder (periodic, no side walls): in static
// equilibrium the contacts crossing the plane through the intruder carry
// the weight of every grain at or above it, sigma_zz = sum m g / A.
TEST(IntruderWindow, VerticalStressAtTheIntruderIsTheWeightAbove) {
  Session s("window_stress");
  s.cmds(granular_preamble("p p f", 0, 0.06, 0, 0.06, 0, 0.2, 0.36));
  s.cmds({"timestep 2e-5", "create_atoms 1 single 0.03 0.03 0.03",
          "set atom 1 diameter 0.01 density 2650", "group intr id 1",
          "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0",
          "fix grav all gravity 9.81 vector 0 0 -1",
          "region bed block 0 0.06 0 0.06 0 0.2 units box",
          "fix pts all particletemplate/sphere 15485863 atom_type 1 density constant 2650 "
          "radius constant 0.005",
          "fix pdd all particledistribution/discrete 15485867 1 pts 1.0",
          "fix ins all insert/pack seed 32452843 distributiontemplate pdd insert_every once "
          "overlapcheck yes all_in yes particles_in_region 320 region bed",
          "fix integr all nve/sphere", "run 1", "unfix ins", "run 30000",
          // a 3-diameter window fits this narrow box (the stress is taken over the whole box)
          "compute win all intruder/window intruder intr width 3 stress yes", "thermo_style custom step ke c_win[7]",
          "run 0"});
  const auto w = s.compute_vector("win");
  LAMMPS_NS::Atom *a = s.lmp()->atom;
  const double zi = a->x[a->map(1)][2];
  double weight = 0.0, ke = 0.0;
  for (int i = 0; i < a->nlocal; i++) {
    if (a->x[i][2] >= zi) weight += a->rmass[i] * 9.81;
    ke += 0.5 * a->rmass[i] * (a->v[i][0] * a->v[i][0] + a->v[i][1] * a->v[i][1] + a->v[i][2] * a->v[i][2]);
  }
  const double expected = weight / (0.06 * 0.06);
  RecordProperty("sigma_zz_Pa", sci(w[SIGMA_ZZ]));
  RecordProperty("weight_above_per_area_Pa", sci(expected));
  RecordProperty("kinetic_energy_J", sci(ke));
  ASSERT_GT(expected, 100.0);
  EXPECT_NEAR(w[SIGMA_ZZ], expected, 0.02 * expected);
  EXPECT_GT(w[PHI], 0.5);
  EXPECT_LT(w[PHI], 0.66);
}
