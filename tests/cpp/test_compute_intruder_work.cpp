// compute intruder/work: Eq. 4 force, Eq. 7 work split and the energy audit,
// against closed forms and conservation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "atom.h"
#include "compute.h"
#include "fix_virtual_spring.h"
#include "lammps.h"
#include "liggghts_session.h"
#include "modify.h"
#include "work_budget.h"

using intruder_test::granular_preamble;
using intruder_test::Session;
using intruder_test::sphere_mass;

namespace {

const double kE = 1e8, kNu = 0.3, kRho = 2650.0, kD = 0.01;

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

std::string sci(double v) {
  char b[32];
  snprintf(b, sizeof b, "%.3e", v);
  return b;
}

// vector indices (0-based) of compute intruder/work
enum {
  FX, FY, FZ, NCONTACT, FWALL, WSPRING, WINTR, WBULK, FRACTION, WINTR_ENERGY, WINTR_LITERAL,
  WPULLER, DKE_INTR, DE_SPRING, DKE_BULK, DPE, DE_CONTACT, DISSIPATION, RESIDUAL, REL_RESIDUAL,
  WCONTACT
};

}  // namespace

// The intruder is pushed by the spring, slowly, against a grain that is not
// integrated (fixed). Quasi-statically the contact force balances the spring
// (F_intr,x = -T) and the Hertz law gives the overlap, T = 4/3 Y* sqrt(R*) d^1.5.
// The contact stores E = 8/15 Y* sqrt(R*) d^2.5 = 2/5 T d. The slow push
// dissipates little, the audit closes, and the two readings of Eq. 7 part:
// the energy reading gives W_bulk/W_spring ~ 1, the literal one ~ 2.
TEST(IntruderWork, QuasiStaticPushStoresTheHertzEnergy) {
  Session s("work_push");
  s.cmds(granular_preamble("p p p", 0, 0.2, 0, 0.05, 0, 0.05, 0.3));
  s.cmds({"timestep 2e-6", "create_atoms 1 single 0.05 0.025 0.025",
          "create_atoms 1 single 0.0605 0.025 0.025",  // a 0.5 mm gap
          "set atom * diameter 0.01 density 2650", "group intr id 1", "group wall id 2",
          "fix integr intr nve/sphere",
          "fix pull intr virtual/spring k 1000 velocity 0.01",
          "compute w intr intruder/work spring pull audit yes", "thermo_style custom step c_w[1]",
          "run 100000"});  // the tether moves 2 mm: overlap ~ 1.5 mm - spring stretch
  const auto w = s.compute_vector("w");
  auto *f = s.spring("pull");
  const double T = f->compute_vector(0);
  LAMMPS_NS::Atom *a = s.lmp()->atom;
  const int i1 = a->map(1), i2 = a->map(2);
  const double overlap = kD - (a->x[i2][0] - a->x[i1][0]);
  const double y_eff = intruder::effective_young(kE, kNu, kE, kNu);
  const double r_eff = kD / 4;
  ASSERT_GT(overlap, 1e-5);
  EXPECT_EQ(w[NCONTACT], 1.0);
  EXPECT_NEAR(w[FX], -T, 2e-3 * T);  // quasi-static force balance
  EXPECT_NEAR(T, intruder::hertz_normal_force(y_eff, r_eff, overlap), 2e-3 * T);
  EXPECT_NEAR(w[DE_CONTACT], 0.4 * T * overlap, 3e-3 * 0.4 * T * overlap);
  EXPECT_GT(w[DISSIPATION], 0.0);
  EXPECT_LT(w[DISSIPATION], 0.01 * w[WPULLER]);
  EXPECT_LT(std::fabs(w[REL_RESIDUAL]), 1e-9);
  EXPECT_NEAR(w[FRACTION], 1.0, 1e-3);  // energy reading: the intruder keeps ~nothing
  EXPECT_NEAR(w[WINTR_LITERAL] / w[WSPRING], -1.0, 2e-3);
  RecordProperty("overlap_m", sci(overlap));
  RecordProperty("dissipation_over_puller_work", sci(w[DISSIPATION] / w[WPULLER]));
}

// Two grains collide head-on in free space. The audit's dissipation equals
// the kinetic energy lost (from the velocities before and after) and the
// effective restitution is close to e = 0.5 (LIGGGHTS derives its Hertz
// damping from the linear-spring relation, so it is not exact; 5 %).
TEST(IntruderWork, HeadOnCollisionDissipatesTheKineticEnergyLost) {
  const double v0 = 0.5;
  Session s("work_collision");
  s.cmds(granular_preamble("p p p", 0, 0.2, 0, 0.05, 0, 0.05, 0.3));
  s.cmds({"timestep 1e-6", "create_atoms 1 single 0.05 0.025 0.025",
          "create_atoms 1 single 0.062 0.025 0.025", "set atom * diameter 0.01 density 2650",
          "group intr id 1", "group other id 2", "fix integr all nve/sphere",
          "velocity intr set " + num(v0) + " 0 0", "velocity other set " + num(-v0) + " 0 0",
          // a spring of negligible stiffness: the compute needs one
          "fix pull intr virtual/spring k 1e-12 velocity 0",
          "compute w intr intruder/work spring pull audit yes", "thermo_style custom step c_w[1]",
          "run 8000"});
  const auto w = s.compute_vector("w");
  LAMMPS_NS::Atom *a = s.lmp()->atom;
  const double v1 = a->v[a->map(1)][0], v2 = a->v[a->map(2)][0];
  ASSERT_LT(v1, 0.0);  // they have bounced
  ASSERT_GT(v2, 0.0);
  const double m = sphere_mass(kD, kRho);
  const double ke_lost = m * v0 * v0 - 0.5 * m * (v1 * v1 + v2 * v2);
  const double e_eff = (v2 - v1) / (2 * v0);
  EXPECT_EQ(w[NCONTACT], 0.0);
  EXPECT_NEAR(w[DE_CONTACT], 0.0, 1e-15);
  EXPECT_NEAR(w[DISSIPATION], ke_lost, 1e-3 * ke_lost);
  EXPECT_NEAR(e_eff, 0.5, 0.05 * 0.5);
  RecordProperty("effective_restitution", sci(e_eff));
  RecordProperty("dissipation_over_ke_lost", sci(w[DISSIPATION] / ke_lost));
}

// A grain sliding on a plane with rotation held: the wall force along the
// drag axis is the Coulomb friction -mu m g, and no grain touches it.
TEST(IntruderWork, WallForceOnASlidingGrainIsCoulombFriction) {
  const double mu = 0.3;
  Session s("work_wall");
  s.cmds(granular_preamble("p p f", 0, 0.2, 0, 0.05, 0, 0.1, mu));
  s.cmds({"timestep 2e-6", "create_atoms 1 single 0.02 0.025 0.005",
          "set atom 1 diameter 0.01 density 2650", "group intr id 1",
          "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0 "
          "store_force yes",
          "fix grav all gravity 9.81 vector 0 0 -1", "fix integr all nve", "run 20000",
          "velocity intr set 0.05 0 0", "fix pull intr virtual/spring k 100 velocity 0.05",
          "compute w intr intruder/work spring pull", "thermo_style custom step c_w[1]",
          "run 5000"});
  const auto w = s.compute_vector("w");
  const double friction = mu * sphere_mass(kD, kRho) * 9.81;
  EXPECT_EQ(w.size(), 11u);  // no audit
  EXPECT_NEAR(w[FWALL], -friction, 1e-6 * friction);
  EXPECT_EQ(w[NCONTACT], 0.0);
  EXPECT_EQ(w[FX], 0.0);
}

namespace {

// A drag of the intruder through the small settled bed for `duration`
// seconds at timestep dt, the audit on; returns the compute's vector.
std::vector<double> bed_drag(const std::string &name, const std::string &bed, double dt,
                             double duration) {
  Session s(name);
  s.cmds(intruder_test::read_small_bed(bed, dt, true));
  s.cmds({"fix pull intr virtual/spring k 1000 velocity 0.5",
          "compute w intr intruder/work spring pull audit yes", "thermo_style custom step c_w[19]",
          "thermo 1000", "run " + std::to_string(static_cast<long>(std::lround(duration / dt)))});
  return s.compute_vector("w");
}

const double kRayleigh = 1.41e-4;  // s, 10 mm grain, E = 1e8 Pa, nu = 0.3, rho = 2650

}  // namespace

// Every term of the audit measured on its own (kinetic energies from
// velocities, potential energy from positions, contact elastic energy from
// overlaps and shear springs, dissipation from the power flowing into the
// contacts) must add up to the puller's work: |residual| < 1 % of it at a
// timestep of 10 % of the Rayleigh time and < 2 % at 20 % (issue targets).
// The residual measured is far smaller (see RecordProperty); it comes from
// the half-step end terms of the trapezoid rule and from round-off. (A force
// the audit cannot separate from contacts is refused: test_process.)
TEST(EnergyAudit, ClosesOnASmallBedAtTenAndTwentyPercentOfTheRayleighTime) {
  intruder_test::settle_small_bed("small_bed_audit.bin");
  for (const double fraction : {0.05, 0.10, 0.20}) {
    const auto w = bed_drag("audit_bed_" + std::to_string(static_cast<int>(fraction * 100)),
                            "small_bed_audit.bin", fraction * kRayleigh, 0.06);
    const std::string tag = "dt_" + std::to_string(static_cast<int>(fraction * 100)) + "pct_";
    RecordProperty(tag + "relative_residual", sci(w[REL_RESIDUAL]));
    RecordProperty(tag + "dissipation_over_puller_work", sci(w[DISSIPATION] / w[WPULLER]));
    RecordProperty(tag + "bulk_fraction_energy", sci(w[FRACTION]));
    ASSERT_GT(w[WPULLER], 0.0);
    EXPECT_GT(w[DISSIPATION], 0.0);
    if (fraction <= 0.10) EXPECT_LT(std::fabs(w[REL_RESIDUAL]), 0.01);
    else EXPECT_LT(std::fabs(w[REL_RESIDUAL]), 0.02);
    // the vector layout: W_bulk = W_spring - W_intruder (default: energy reading)
    EXPECT_NEAR(w[WBULK], w[WSPRING] - w[WINTR_ENERGY], 1e-12 * w[WSPRING]);
  }
}

// run N, write_restart, read_restart, run N  ==  run N; run N, for all 21
// values, to 1e-12 (sliding contact on the base and a grain-grain contact).
TEST(IntruderWork, RestartContinuesTheIntegrals) {
  auto start = [](Session &s) {
    s.cmds(granular_preamble("p p f", 0, 0.2, 0, 0.05, 0, 0.1, 0.3));
    s.cmds({"timestep 2e-6", "create_atoms 1 single 0.02 0.025 0.005",
            "create_atoms 1 single 0.0305 0.025 0.005", "set atom * diameter 0.01 density 2650",
            "group intr id 1",
            "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0 "
            "store_force yes",
            "fix grav all gravity 9.81 vector 0 0 -1", "fix integr all nve", "run 5000",
            "fix pull intr virtual/spring k 100 velocity 0.05",
            "compute w intr intruder/work spring pull audit yes",
            "thermo_style custom step c_w[1]"});
  };
  const int N = 4000;
  std::vector<double> split, resumed;
  {
    Session s("work_restart_split");
    start(s);
    s.cmd("run " + std::to_string(N));
    s.cmd("run " + std::to_string(N));
    split = s.compute_vector("w");
  }
  {
    Session s("work_restart_first");
    start(s);
    s.cmd("run " + std::to_string(N));
    s.cmd("write_restart work_restart.bin");
  }
  {
    Session s("work_restart_second");
    s.cmds({"atom_style granular", "atom_modify map array", "read_restart work_restart.bin",
            "newton off", "communicate single vel yes", "neighbor 0.002 bin",
            "neigh_modify delay 0", "fix m1 all property/global youngsModulus peratomtype 1e8",
            "fix m2 all property/global poissonsRatio peratomtype 0.3",
            "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
            "fix m4 all property/global coefficientFriction peratomtypepair 1 0.3",
            "pair_style gran model hertz tangential history", "pair_coeff * *", "timestep 2e-6",
            "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0 "
            "store_force yes",
            "fix grav all gravity 9.81 vector 0 0 -1", "fix integr all nve",
            "fix pull intr virtual/spring k 100 velocity 0.05",
            "compute w intr intruder/work spring pull audit yes",
            "thermo_style custom step c_w[1]", "run " + std::to_string(N)});
    resumed = s.compute_vector("w");
  }
  ASSERT_EQ(split.size(), 21u);
  ASSERT_GT(split[WPULLER], 0.0);
  ASSERT_NE(split[WINTR_LITERAL], 0.0);  // the grains touched
  for (size_t i = 0; i < split.size(); i++)
    EXPECT_NEAR(resumed[i], split[i], 1e-12 * std::fabs(split[i]) + 1e-300) << "element " << i + 1;
}

namespace {

// elements 22-26 (0-based 21-25) with readings yes
enum { FDAMP = 21, DVISC, DFRIC, FNEIGH, NNEIGH };

// Two grains collide in free space: the intruder (at rest or moving) and grain 2,
// at relative speed 2 v0 along x, grain 2 offset by `b` across it (0: head-on).
std::vector<double> collision(const std::string &name, double v0, double b, double *ke_lost) {
  Session s(name);
  s.cmds(granular_preamble("p p p", 0, 0.2, 0, 0.05, 0, 0.05, 0.3));
  s.cmds({"timestep 1e-6", "create_atoms 1 single 0.05 0.025 0.025",
          "create_atoms 1 single 0.062 " + num(0.025 + b) + " 0.025",
          "set atom * diameter 0.01 density 2650", "group intr id 1", "group other id 2",
          "fix integr all nve/sphere", "velocity intr set " + num(v0) + " 0 0",
          "velocity other set " + num(-v0) + " 0 0",
          "fix pull intr virtual/spring k 1e-12 velocity 0",
          "compute w intr intruder/work spring pull readings yes audit yes",
          "thermo_style custom step c_w[1]", "run 8000"});
  LAMMPS_NS::Atom *a = s.lmp()->atom;
  const double m = sphere_mass(kD, kRho), inertia = 0.4 * m * 0.25 * kD * kD;
  double ke = 0.0;
  for (int t = 1; t <= 2; t++) {
    const int i = a->map(t);
    for (int c = 0; c < 3; c++)
      ke += 0.5 * m * a->v[i][c] * a->v[i][c] + 0.5 * inertia * a->omega[i][c] * a->omega[i][c];
  }
  *ke_lost = m * v0 * v0 - ke;
  return s.compute_vector("w");
}

}  // namespace

// Head-on, there is no tangential force: all the kinetic energy lost goes into the
// normal dashpots, so the viscous dissipation at the intruder's contacts equals it,
// and nothing slides. The readings take the power from the half-step velocities the
// pair style used (post_force), not the integrator's full-step ones (which ghost atoms
// lack there), a first-order error of order dt / t_c: the Hertz contact lasts
// t_c ~ 2.87 (m*^2 / (R* Y*^2 v))^(1/5) ~ 4e-4 s here, dt = 1e-6 s, so the tolerance is
// 2 dt / t_c = 5e-3 (measured: 1.5e-3; the audit's full-step accounting is exact).
TEST(Readings, HeadOnCollisionViscousDissipationIsTheKineticEnergyLost) {
  double ke_lost = 0.0;
  const auto w = collision("read_headon", 0.5, 0.0, &ke_lost);
  ASSERT_EQ(w.size(), 26u);
  ASSERT_GT(ke_lost, 0.0);
  EXPECT_NEAR(w[DVISC], ke_lost, 5e-3 * ke_lost);
  EXPECT_NEAR(w[DFRIC], 0.0, 1e-12 * ke_lost);
  EXPECT_NEAR(w[DISSIPATION], ke_lost, 1e-9 * ke_lost);  // the audit measures the same, exactly
  EXPECT_EQ(w[FDAMP], 0.0);  // apart again: no force
  EXPECT_EQ(w[NNEIGH], 0.0);
  RecordProperty("viscous_over_ke_lost", sci(w[DVISC] / ke_lost));
}

// Off-centre (impact parameter 4 mm of the 10 mm contact distance) the contact also
// sticks and slides tangentially: the viscous and the friction dissipation together
// are the energy lost, translation and rotation (the tangential spring's energy is
// returned when the grains part; LIGGGHTS' k_t changes with the overlap, so that is
// not exact: 2 %).
TEST(Readings, ObliqueCollisionDissipationSplitsIntoDashpotsAndSliding) {
  double ke_lost = 0.0;
  const auto w = collision("read_oblique", 0.5, 0.004, &ke_lost);
  ASSERT_GT(ke_lost, 0.0);
  EXPECT_GT(w[DFRIC], 0.0);   // it slid
  EXPECT_GT(w[DVISC], 0.0);
  EXPECT_NEAR(w[DVISC] + w[DFRIC], ke_lost, 0.02 * ke_lost);
  RecordProperty("viscous_over_ke_lost", sci(w[DVISC] / ke_lost));
  RecordProperty("friction_over_ke_lost", sci(w[DFRIC] / ke_lost));
}

// The slow push of QuasiStaticPushStoresTheHertzEnergy: the contact is elastic
// within 0.1 % (the dashpot part of the force vanishes quasi-statically), and the
// little it dissipates is the audit's dissipation.
TEST(Readings, QuasiStaticPushDampingPartVanishes) {
  Session s("read_push");
  s.cmds(granular_preamble("p p p", 0, 0.2, 0, 0.05, 0, 0.05, 0.3));
  s.cmds({"timestep 2e-6", "create_atoms 1 single 0.05 0.025 0.025",
          "create_atoms 1 single 0.0605 0.025 0.025", "set atom * diameter 0.01 density 2650",
          "group intr id 1", "fix integr intr nve/sphere",
          "fix pull intr virtual/spring k 1000 velocity 0.01",
          "compute w intr intruder/work spring pull audit yes readings yes",
          "thermo_style custom step c_w[1]", "run 100000"});
  const auto w = s.compute_vector("w");
  const double T = s.spring("pull")->compute_vector(0);
  ASSERT_GT(T, 0.1);
  EXPECT_EQ(w[NCONTACT], 1.0);
  EXPECT_LT(std::fabs(w[FDAMP]), 1e-3 * T);
  EXPECT_GT(w[DVISC], 0.0);
  EXPECT_NEAR(w[DVISC] + w[DFRIC], w[DISSIPATION], 0.02 * w[DISSIPATION]);
  RecordProperty("damping_over_tension", sci(w[FDAMP] / T));
}

// A column at rest on a held intruder (not integrated): grain 2 on it, grain 3 on
// grain 2, gravity along -z, the spring's axis z. The contact force on the intruder
// carries both weights, F_intr,z = -(m2 + m3) g; the net contact force on its only
// neighbour, grain 2, balances grain 2's weight alone, +m2 g.
TEST(Readings, NeighbourForceOfAColumnIsItsOwnWeight) {
  Session s("read_column");
  s.cmds(granular_preamble("p p f", 0, 0.05, 0, 0.05, 0, 0.2, 0.3));
  s.cmds({"timestep 2e-6", "create_atoms 1 single 0.025 0.025 0.02",
          "create_atoms 1 single 0.025 0.025 0.03", "create_atoms 1 single 0.025 0.025 0.04",
          "set atom * diameter 0.01 density 2650", "group intr id 1", "group grains id 2 3",
          "fix grav all gravity 9.81 vector 0 0 -1", "fix integr grains nve/sphere",
          "fix pull intr virtual/spring k 1e-12 velocity 0 axis z",
          "compute w intr intruder/work spring pull readings yes",
          "thermo_style custom step c_w[1]", "run 50000"});
  const auto w = s.compute_vector("w");
  const double mg = sphere_mass(kD, kRho) * 9.81;
  EXPECT_NEAR(w[FZ], -2 * mg, 1e-4 * mg);
  EXPECT_NEAR(w[FNEIGH], mg, 1e-4 * mg);
  EXPECT_EQ(w[NNEIGH], 1.0);
  EXPECT_LT(std::fabs(w[FDAMP]), 1e-4 * mg);  // at rest: no dashpot force
}
