// fix virtual/spring against closed-form solutions and conservation laws.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "atom.h"
#include "fix_virtual_spring.h"
#include "liggghts_session.h"

using intruder_test::granular_preamble;
using intruder_test::read_table;
using intruder_test::Session;
using intruder_test::sphere_mass;

namespace {

const double kD = 0.010;     // grain diameter [m] (Table 1)
const double kRho = 2650.0;  // density [kg/m^3] (Table 1)
const double kG = 9.81;

std::string sci(double v) {
  char b[32];
  snprintf(b, sizeof b, "%.3e", v);
  return b;
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// One grain of diameter kD in a periodic, gravity-free box, pulled by the spring;
// every step printed with 15 significant digits:
//   T x_cm W_spring W_puller E_el KE v_x   (fix print: steps 1..steps)
void free_intruder(Session &s, const std::string &spring_args, double dt, int steps,
                   const std::string &table) {
  s.cmds(granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5));
  s.cmds({"timestep " + num(dt), "create_atoms 1 single 0.05 0.05 0.05",
          "set atom 1 diameter " + num(kD) + " density " + num(kRho), "group intr id 1",
          "fix integr all nve/sphere", "fix pull intr virtual/spring " + spring_args,
          "variable T equal f_pull[1]", "variable x equal f_pull[4]",
          "variable ws equal f_pull[6]", "variable wp equal f_pull[7]",
          "variable ee equal f_pull[8]", "variable vx equal f_pull[5]",
          "variable ke equal 0.5*mass[1]*(vx[1]^2+vy[1]^2+vz[1]^2)",
          "fix out all print 1 \"${T} ${x} ${ws} ${wp} ${ee} ${ke} ${vx}\" file " + table +
              " screen no title none",
          "run " + std::to_string(steps)});
}

}  // namespace

// x(t) = V t - (V/w) sin(w t),  T(t) = (K V / w) sin(w t),  w = sqrt(K/m).
// Velocity-Verlet on this oscillator has a frequency error (w dt)^2/24, so the
// phase drifts by (w dt)^2 (w t)/24 and the amplitude carries an O((w dt)^2)
// shadow term: the error in e = x_tether - x relative to V/w is bounded by
// (w dt)^2 (1 + w t / 24). The tolerance is twice that bound.
TEST(FreeIntruder, MatchesClosedFormEveryStep) {
  const double K = 1000.0, V = 0.1, dt = 1e-6;
  const double m = sphere_mass(kD, kRho);
  const double w = std::sqrt(K / m);
  const int steps = static_cast<int>(std::ceil(2 * 2 * M_PI / w / dt));  // two periods
  Session s("free_closed_form");
  free_intruder(s, "k " + num(K) + " velocity " + num(V), dt, steps, "free_closed_form.txt");
  const auto rows = read_table("free_closed_form.txt");
  ASSERT_EQ(rows.size(), static_cast<size_t>(steps));  // steps 1 .. steps
  const double x0 = 0.05;
  const double amp = V / w;
  double worst_x = 0.0, worst_t = 0.0;
  for (size_t n = 0; n < rows.size(); n++) {
    const double t = (n + 1) * dt;
    const double wt = w * t;
    const double tol = 2.0 * (w * dt) * (w * dt) * (1.0 + wt / 24.0);
    const double x_exact = V * t - amp * std::sin(wt);
    const double t_exact = K * amp * std::sin(wt);
    const double ex = std::fabs(rows[n][1] - x0 - x_exact) / amp;
    const double et = std::fabs(rows[n][0] - t_exact) / (K * amp);
    worst_x = std::max(worst_x, ex / tol);
    worst_t = std::max(worst_t, et / tol);
    ASSERT_LE(ex, tol) << "position at step " << n;
    ASSERT_LE(et, tol) << "tension at step " << n;
  }
  RecordProperty("worst_position_error_over_tolerance", sci(worst_x));
  RecordProperty("worst_tension_error_over_tolerance", sci(worst_t));
}

// Work-energy balance of the same run. W_spring = KE holds to O((w dt)^2)
// (1e-6 of the largest puller work here). W_puller - W_spring = E_el holds by
// construction of the trapezoid rule, up to round-off: e = x_tether - x is a
// difference of two ~0.05 m numbers, each step's dx carries an absolute
// round-off of ~eps |x|, so after n steps the identity holds to
// 4 eps n T_max |x|.
TEST(FreeIntruder, WorkEqualsKineticPlusElasticEnergy) {
  const double K = 1000.0, V = 0.1, dt = 1e-6;
  const double w = std::sqrt(K / sphere_mass(kD, kRho));
  const int steps = static_cast<int>(std::ceil(2 * 2 * M_PI / w / dt));
  Session s("free_energy");
  free_intruder(s, "k " + num(K) + " velocity " + num(V), dt, steps, "free_energy.txt");
  const auto rows = read_table("free_energy.txt");
  double scale = 0.0;
  for (const auto &r : rows) scale = std::max(scale, std::fabs(r[3]));
  ASSERT_GT(scale, 0.0);
  const double eps = std::numeric_limits<double>::epsilon();
  const double t_max = K * V / w, x_max = 0.06;
  double worst = 0.0;
  for (size_t n = 0; n < rows.size(); n++) {
    const double ws = rows[n][2], wp = rows[n][3], ee = rows[n][4], ke = rows[n][5];
    worst = std::max(worst, std::fabs(ws - ke) / scale);
    ASSERT_NEAR(wp, ke + ee, 1e-6 * scale) << "puller work vs KE + E_el at step " << n;
    ASSERT_NEAR(ws, ke, 1e-6 * scale) << "spring work vs KE at step " << n;
    ASSERT_NEAR(wp - ws, ee, 4 * eps * (n + 1) * t_max * x_max) << "trapezoid identity, step " << n;
  }
  RecordProperty("worst_relative_spring_work_minus_ke", sci(worst));
}

// A tension-only cable: T >= 0 always. Pulled from rest, the intruder gains
// the impulse of the first half period, int T dt = 2 m V, and then coasts at
// 2V with the cable slack, because it outruns the tether.
TEST(Cable, NeverPushesAndTheIntruderCoastsAtTwiceV) {
  const double K = 1000.0, V = 0.1, dt = 1e-6;
  const double w = std::sqrt(K / sphere_mass(kD, kRho));
  const int steps = static_cast<int>(std::ceil(2 * M_PI / w / dt));  // one period
  Session s("cable_coast");
  free_intruder(s, "k " + num(K) + " velocity " + num(V) + " cable yes", dt, steps,
                "cable_coast.txt");
  const auto rows = read_table("cable_coast.txt");
  for (size_t n = 0; n < rows.size(); n++) ASSERT_GE(rows[n][0], 0.0) << "step " << n;
  // After the half period the cable is slack: T = 0 and v = 2V to O(w dt).
  const size_t half = static_cast<size_t>(std::ceil(M_PI / w / dt)) + 2;
  for (size_t n = half; n < rows.size(); n++) {
    ASSERT_EQ(rows[n][0], 0.0) << "step " << n;
    ASSERT_NEAR(rows[n][6], 2.0 * V, 2.0 * V * w * dt) << "step " << n;
  }
}

// The tether 10 mm behind a resting intruder: a cable is slack (T = 0, the
// intruder stays at rest); a spring pushes with T = -K * 0.01.
TEST(Cable, CompressedCableGivesZeroTension) {
  for (const bool cable : {true, false}) {
    Session s(cable ? "cable_compressed" : "spring_compressed");
    s.cmds(granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5));
    s.cmds({"timestep 1e-6", "create_atoms 1 single 0.05 0.05 0.05",
            "set atom 1 diameter 0.01 density 2650", "group intr id 1",
            "fix integr all nve/sphere",
            std::string("fix pull intr virtual/spring k 1000 velocity 0 tether 0.04 cable ") +
                (cable ? "yes" : "no"),
            "run 0"});
    auto *f = s.spring("pull");
    EXPECT_DOUBLE_EQ(f->compute_vector(1), -0.01);
    EXPECT_DOUBLE_EQ(f->compute_vector(0), cable ? 0.0 : -10.0);
    EXPECT_DOUBLE_EQ(f->compute_vector(7), cable ? 0.0 : 0.05);
    s.cmd("run 100");
    const double t = 100 * 1e-6;
    if (cable) {
      EXPECT_EQ(f->compute_vector(0), 0.0);
      EXPECT_EQ(f->compute_vector(3), 0.05);  // not moved
      EXPECT_EQ(f->compute_vector(7), 0.0);   // no elastic energy in a slack cable
    } else {
      // pushed back by ~10 N: displacement -(10 N / m) t^2 / 2, to 1 % (the
      // force falls by 0.4 % over the 36 um it moves)
      const double expected = -10.0 / sphere_mass(kD, kRho) * t * t / 2;
      EXPECT_NEAR(f->compute_vector(3) - 0.05, expected, 0.01 * std::fabs(expected));
    }
  }
}

namespace {

// A grain resting on a frictional plane under gravity, started at the drag
// velocity V with the tether at its centre. It is created just touching the
// plane (its static Hertz overlap under its weight is ~2 um). `integrator` is nve (translation
// only: rotation held) or nve/sphere (rotation free). Writes step, T.
void drag_on_plane(Session &s, const std::string &integrator, double K, double V, double mu,
                   double dt, int settle_steps, int steps, const std::string &table,
                   const std::string &keywords = "") {
  s.cmds(granular_preamble("p p f", 0, 0.2, 0, 0.05, 0, 0.1, mu));
  s.cmds({"timestep " + num(dt), "create_atoms 1 single 0.02 0.025 0.005",
          "set atom 1 diameter 0.01 density 2650", "group intr id 1",
          "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0",
          "fix grav all gravity 9.81 vector 0 0 -1", "fix integr all " + integrator,
          "run " + std::to_string(settle_steps),  // come to rest on the plane
          "velocity intr set " + num(V) + " 0 0",
          "fix pull intr virtual/spring k " + num(K) + " velocity " + num(V) + keywords,
          "variable T equal f_pull[1]", "variable vx equal f_pull[5]",
          "fix out all print 1 \"${T} ${vx}\" file " + table + " screen no title none",
          "run " + std::to_string(steps)});
}

// Mean of column c over the last `n` rows.
double tail_mean(const std::vector<std::vector<double>> &rows, size_t n, size_t c) {
  double sum = 0.0;
  for (size_t i = rows.size() - n; i < rows.size(); i++) sum += rows[i][c];
  return sum / n;
}

}  // namespace

// Steady sliding with Coulomb friction: the tension balances mu N = mu m g.
// Started at v = V with T = 0, the intruder oscillates about the steady state
// with the spring period; the mean is taken over a whole number of periods.
// V exceeds mu g sqrt(m/K) so the intruder never stops (no sticking).
TEST(Friction, SlidingGrainSteadyTensionIsMuMg) {
  const double K = 100.0, V = 0.05, dt = 2e-6, mu = std::tan(16.6 * M_PI / 180.0);
  const double m = sphere_mass(kD, kRho);
  ASSERT_GT(V, mu * kG * std::sqrt(m / K));
  const double period = 2 * M_PI / std::sqrt(K / m);
  const int window = static_cast<int>(std::lround(10 * period / dt));  // 10 periods
  Session s("friction_slide");
  drag_on_plane(s, "nve", K, V, mu, dt, 20000, window + 5000, "friction_slide.txt");
  const auto rows = read_table("friction_slide.txt");
  const double mean_t = tail_mean(rows, window, 0);
  const double expected = mu * m * kG;
  RecordProperty("mean_tension_over_mu_m_g", sci(mean_t / expected));
  EXPECT_NEAR(mean_t, expected, 0.02 * expected);
  for (size_t i = rows.size() - window; i < rows.size(); i++) ASSERT_GT(rows[i][1], 0.0);
}

// With rotation free and no rolling resistance the grain rolls: after the
// slip phase the static friction does no work and the mean tension falls to
// ~0 (here below 5 % of mu m g) over whole periods of the rolling oscillator,
// whose mass is 7/5 m.
TEST(Friction, RollingGrainSteadyTensionVanishes) {
  const double K = 100.0, V = 0.05, dt = 2e-6, mu = std::tan(16.6 * M_PI / 180.0);
  const double m = sphere_mass(kD, kRho);
  const double period = 2 * M_PI / std::sqrt(K / (1.4 * m));
  const int window = static_cast<int>(std::lround(10 * period / dt));
  Session s("friction_roll");
  drag_on_plane(s, "nve/sphere", K, V, mu, dt, 20000, window + 10000, "friction_roll.txt");
  const auto rows = read_table("friction_roll.txt");
  const double mean_t = tail_mean(rows, window, 0);
  RecordProperty("mean_tension_over_mu_m_g", sci(mean_t / (mu * m * kG)));
  EXPECT_LT(std::fabs(mean_t), 0.05 * mu * m * kG);
}

// rotate no under nve/sphere: the fix holds the grain's spin at zero, so it slides like the
// translation-only integrator above and the mean tension is again mu m g (not the ~0 of a
// rolling grain), and its angular velocity stays exactly 0.
TEST(Friction, RotateNoSlidesLikeAHeldGrain) {
  const double K = 100.0, V = 0.05, dt = 2e-6, mu = std::tan(16.6 * M_PI / 180.0);
  const double m = sphere_mass(kD, kRho);
  const double period = 2 * M_PI / std::sqrt(K / m);
  const int window = static_cast<int>(std::lround(10 * period / dt));
  Session s("friction_rotate_no");
  drag_on_plane(s, "nve/sphere", K, V, mu, dt, 20000, window + 5000, "friction_rotate_no.txt",
                " rotate no");
  const auto rows = read_table("friction_rotate_no.txt");
  const double mean_t = tail_mean(rows, window, 0);
  const double expected = mu * m * kG;
  RecordProperty("mean_tension_over_mu_m_g", sci(mean_t / expected));
  EXPECT_NEAR(mean_t, expected, 0.02 * expected);
  double **omega = s.lmp()->atom->omega;
  for (int d = 0; d < 3; d++) EXPECT_EQ(omega[0][d], 0.0);
}

namespace {

// A grain on a frictional plane, started at V under the spring. `integrator`:
// nve (rotation held, the contact slides) or nve/sphere (it slides, then rolls).
std::vector<std::string> plane_settings(const std::string &integrator) {
  return {"neighbor 0.002 bin", "neigh_modify delay 0",
          "fix m1 all property/global youngsModulus peratomtype 1e8",
          "fix m2 all property/global poissonsRatio peratomtype 0.3",
          "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
          "fix m4 all property/global coefficientFriction peratomtypepair 1 0.3",
          "pair_style gran model hertz tangential history", "pair_coeff * *", "timestep 2e-6",
          "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0",
          "fix grav all gravity 9.81 vector 0 0 -1", "fix integr all " + integrator};
}

void plane_start(Session &s, const std::string &integrator) {
  s.cmds({"atom_style granular", "atom_modify map array", "boundary p p f", "newton off",
          "communicate single vel yes", "units si",
          "region box block 0 0.2 0 0.05 0 0.1 units box", "create_box 1 box",
          "create_atoms 1 single 0.02 0.025 0.005", "set atom 1 diameter 0.01 density 2650",
          "group intr id 1"});
  s.cmds(plane_settings(integrator));
  s.cmds({"run 20000", "velocity intr set 0.05 0 0",
          "fix pull intr virtual/spring k 100 velocity 0.05"});
}

// read_restart does not restore newton and communicate settings.
std::vector<std::string> read_restart_commands(const std::string &file) {
  return {"atom_style granular", "atom_modify map array", "read_restart " + file,
          "newton off", "communicate single vel yes"};
}

std::vector<double> spring_vector(Session &s) {
  std::vector<double> v;
  for (int i = 0; i < 8; i++) v.push_back(s.spring("pull")->compute_vector(i));
  return v;
}

void expect_same(const std::vector<double> &a, const std::vector<double> &b, double rel,
                 const std::string &what) {
  for (size_t i = 0; i < a.size(); i++)
    EXPECT_NEAR(a[i], b[i], rel * std::fabs(b[i])) << what << ", vector element " << i + 1;
}

}  // namespace

// run N, write_restart, (new instance) read_restart, run N  ==  run N; run N
// in one instance, to 1e-12, for a grain on a frictional plane (the wall's
// contact history is part of the state).
//
// With rotation held (nve, a sliding contact) run N; run N is also identical
// to run 2N. With rotation free it is not: LIGGGHTS recomputes the contact
// forces in the setup of every run, and for a rolling contact the recomputed
// tangential force differs from the one of the last step (measured: 2.6e-10
// relative in T after 2 x 3000 steps, with no restart involved). That is a
// property of the stock contact model; the restart adds nothing to it.
TEST(Restart, RoundTripContinuesTheIntegralsExactly) {
  const int N = 3000;
  for (const std::string integrator : {"nve", "nve/sphere"}) {
    std::vector<double> straight, split, resumed;
    {
      Session s("restart_straight");
      plane_start(s, integrator);
      s.cmd("run " + std::to_string(2 * N));
      straight = spring_vector(s);
    }
    {
      Session s("restart_split");
      plane_start(s, integrator);
      s.cmd("run " + std::to_string(N));
      s.cmd("run " + std::to_string(N));
      split = spring_vector(s);
    }
    {
      Session s("restart_first_half");
      plane_start(s, integrator);
      s.cmd("run " + std::to_string(N));
      s.cmd("write_restart restart_half.bin");
    }
    {
      Session s("restart_second_half");
      s.cmds(read_restart_commands("restart_half.bin"));
      s.cmds(plane_settings(integrator));
      s.cmd("fix pull intr virtual/spring k 100 velocity 0.05");
      s.cmd("run " + std::to_string(N));
      resumed = spring_vector(s);
    }
    ASSERT_GT(std::fabs(straight[5]), 0.0);  // the spring has done work
    expect_same(resumed, split, 1e-12, integrator + ": restart vs split run");
    if (integrator == "nve") expect_same(split, straight, 1e-12, "nve: split vs straight run");
  }
}

// fix virtual/spring and the stock construction (fix addforce with an
// equal-style variable) pull the same spring through the same bed. The two
// differ only in round-off (tether position accumulated vs V*step*dt), so the
// trajectories agree to round-off until the bed's chaos amplifies it; later
// only statistics can agree.
TEST(CrossCheck, SameTrajectoryAsAddforceWithVariable) {
  intruder_test::settle_small_bed("small_bed.bin");
  const double K = 1000.0, V = 0.5;
  const int steps = 3000, early = 300;
  std::vector<std::vector<double>> ours, stock;
  for (const bool mine : {true, false}) {
    Session s(mine ? "crosscheck_ours" : "crosscheck_stock");
    s.cmds(intruder_test::read_small_bed("small_bed.bin", 2e-5, false));
    s.cmd("variable xi equal xcm(intr,x)");
    s.cmd("variable x0 equal ${xi}");
    s.cmd("variable now equal step");
    s.cmd("variable step0 equal ${now}");
    if (mine) {
      s.cmd("fix pull intr virtual/spring k " + num(K) + " velocity " + num(V));
      s.cmd("variable T equal f_pull[1]");
    } else {
      s.cmd("variable T equal " + num(K) + "*(v_x0+" + num(V) + "*(step-v_step0)*dt-xcm(intr,x))");
      s.cmd("fix pull intr addforce v_T 0.0 0.0");
    }
    const std::string table = mine ? "crosscheck_ours.txt" : "crosscheck_stock.txt";
    s.cmd("fix out all print 1 \"${xi} ${T}\" file " + table + " screen no title none");
    s.cmd("run " + std::to_string(steps));
    (mine ? ours : stock) = read_table(table);
  }
  ASSERT_EQ(ours.size(), stock.size());
  double worst_early = 0.0;
  for (int n = 0; n < early; n++) worst_early = std::max(worst_early, std::fabs(ours[n][0] - stock[n][0]));
  RecordProperty("max_position_difference_first_300_steps_m", sci(worst_early));
  EXPECT_LT(worst_early, 1e-12);  // 1e-10 of the grain diameter
  double worst_all = 0.0;
  for (size_t n = 0; n < ours.size(); n++) worst_all = std::max(worst_all, std::fabs(ours[n][0] - stock[n][0]));
  RecordProperty("max_position_difference_all_steps_m", sci(worst_all));

  // Later: the mean tension over the rest of the drag agrees within the spread
  // of the tension (standard error of two correlated series, taken loosely as
  // the standard deviation over sqrt(number of 100-step blocks)).
  double ma = 0, mb = 0, va = 0;
  const int n_late = steps - early;
  for (int n = early; n < steps; n++) { ma += ours[n][1]; mb += stock[n][1]; }
  ma /= n_late;
  mb /= n_late;
  for (int n = early; n < steps; n++) va += (ours[n][1] - ma) * (ours[n][1] - ma);
  const double sd = std::sqrt(va / n_late);
  RecordProperty("mean_tension_ours_N", sci(ma));
  RecordProperty("mean_tension_stock_N", sci(mb));
  RecordProperty("tension_sd_N", sci(sd));
  EXPECT_GT(ma, 0.0);
  EXPECT_LT(std::fabs(ma - mb), 3.0 * sd / std::sqrt(n_late / 100.0));
}

// fix_modify energy yes: LIGGGHTS adds the fix's scalar to the potential
// energy, so the scalar becomes E_el and thermo's pe equals it (a lone grain
// has no other potential energy); T stays available as element 1.
TEST(Energy, FixModifyEnergyAddsTheElasticEnergyToPe) {
  Session s("energy_yes");
  free_intruder(s, "k 1000 velocity 0.1", 1e-6, 2000, "energy_yes.txt");
  s.cmds({"fix_modify pull energy yes", "compute epot all pe", "variable pe equal c_epot",
          "thermo_style custom step c_epot", "run 0"});
  auto *f = s.spring("pull");
  const double e_el = f->compute_vector(7);
  ASSERT_GT(e_el, 0.0);
  EXPECT_DOUBLE_EQ(f->compute_scalar(), e_el);
  EXPECT_NEAR(s.equal("pe"), e_el, 1e-12 * e_el);
  EXPECT_NE(f->compute_vector(0), e_el);  // T is still T
  s.cmds({"fix_modify pull energy no", "run 0"});
  EXPECT_DOUBLE_EQ(f->compute_scalar(), f->compute_vector(0));
}

// The largest relative difference, element by element, between two tables of the same
// shape (two runs that should agree); records it as a test property.
static double worst_relative_difference(const std::string &a, const std::string &b) {
  const auto ra = read_table(a), rb = read_table(b);
  EXPECT_EQ(ra.size(), rb.size());
  double worst = ra.size() == rb.size() ? 0.0 : 1.0;
  for (size_t n = 0; n < std::min(ra.size(), rb.size()); n++)
    for (size_t c = 0; c < ra[n].size(); c++)
      worst = std::max(worst, std::fabs(ra[n][c] - rb[n][c]) / (std::fabs(ra[n][c]) + 1e-30));
  ::testing::Test::RecordProperty("worst_relative_difference", sci(worst));
  return worst;
}

// A guide point on the line of the drag changes nothing: the wire from the
// intruder to the guide is then parallel to the axis and q = g_x - |g - r| = x.
TEST(Guide, OnTheAxisLineGivesTheSameTrajectory) {
  const double K = 1000.0, V = 0.1, dt = 1e-6;
  const int steps = 3000;
  Session a("guide_line_off"), b("guide_line_on");
  free_intruder(a, "k " + num(K) + " velocity " + num(V), dt, steps, "guide_line_off.txt");
  free_intruder(b, "k " + num(K) + " velocity " + num(V) + " guide 0.09 0.05 0.05", dt, steps,
                "guide_line_on.txt");
  const double worst = worst_relative_difference("guide_line_off.txt", "guide_line_on.txt");
  EXPECT_LT(worst, 1e-12);
  b.cmds({"variable yc equal y[1]", "variable zc equal z[1]"});
  EXPECT_EQ(b.equal("yc"), 0.05);  // nothing pulls it off the line
  EXPECT_EQ(b.equal("zc"), 0.05);
}

// Off the line the force points at the guide: F = T (g - r)/|g - r| with
// T = K (tether - q), q = g_x - |g - r|. Gravity-free, at rest, tether set
// so that the extension is e: one force evaluation (run 0) checks direction
// and magnitude against the closed form.
TEST(Guide, ForcePointsAtTheGuideWithTheWireTension) {
  const double K = 2000.0, gx = 0.09, gz = 0.07, x = 0.05, z = 0.05, e = 0.004;
  const double L = std::hypot(gx - x, gz - z);
  const double tether = gx - L + e;
  Session s("guide_force");
  s.cmds(granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5));
  s.cmds({"timestep 1e-6", "create_atoms 1 single 0.05 0.05 0.05",
          "set atom 1 diameter " + num(kD) + " density " + num(kRho), "group intr id 1",
          "fix integr all nve/sphere",
          "fix pull intr virtual/spring k " + num(K) + " velocity 0 tether " + num(tether) +
              " guide " + num(gx) + " 0.05 " + num(gz),
          "variable fx equal fx[1]", "variable fy equal fy[1]", "variable fz equal fz[1]",
          "variable T equal f_pull[1]", "variable ext equal f_pull[2]", "run 0"});
  const double T = K * e;
  EXPECT_NEAR(s.equal("T"), T, 1e-12 * T);
  EXPECT_NEAR(s.equal("ext"), e, 1e-12);
  EXPECT_NEAR(s.equal("fx"), T * (gx - x) / L, 1e-12 * T);
  EXPECT_NEAR(s.equal("fz"), T * (gz - z) / L, 1e-12 * T);
  EXPECT_EQ(s.equal("fy"), 0.0);
}

// A grain swinging on the spring with the tether fixed (V = 0, tether 0.052 m; the grain at
// the box centre with velocity (0, 0.2, -0.1) m/s; 40 000 steps of 5e-7 s): the largest
// relative error of KE + E_el, how far it swung across the line (|y - 0.05|), and w dt.
// Every step: W_puller = 0 and W_spring = the KE gained (to 1e-6 of the energy).
struct Swing {
  double worst, y_span, w, wdt;
};

static Swing swing_with_fixed_tether(const std::string &name, const std::string &spring_options) {
  const double K = 1000.0, dt = 5e-7;
  const int steps = 40000;
  Session s(name);
  s.cmds(granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5));
  s.cmds({"timestep " + num(dt), "create_atoms 1 single 0.05 0.05 0.05",
          "set atom 1 diameter " + num(kD) + " density " + num(kRho), "group intr id 1",
          "velocity all set 0 0.2 -0.1", "fix integr all nve/sphere",
          "fix pull intr virtual/spring k " + num(K) + " velocity 0 tether 0.052 " + spring_options,
          "variable ws equal f_pull[6]", "variable wp equal f_pull[7]", "variable ee equal f_pull[8]",
          "variable ke equal 0.5*mass[1]*(vx[1]^2+vy[1]^2+vz[1]^2)", "variable yc equal y[1]",
          "fix out all print 1 \"${ws} ${wp} ${ee} ${ke} ${yc}\" file " + name + ".txt screen no title none",
          "run " + std::to_string(steps)});
  const auto rows = read_table(name + ".txt");
  EXPECT_EQ(rows.size(), static_cast<size_t>(steps));
  const double m = sphere_mass(kD, kRho);
  const double ke0 = 0.5 * m * (0.2 * 0.2 + 0.1 * 0.1);
  // the spring starts 2 mm long: guide at x = 0.09 puts q = 0.09 - 0.04 = 0.05 against the
  // tether's 0.052; tether3d puts P = (0.052, 0.05, 0.05) 2 mm from the grain
  const double e0 = 0.5 * K * 0.002 * 0.002;
  Swing out{0.0, 0.0, std::sqrt(K / m), std::sqrt(K / m) * dt};
  for (const auto &r : rows) {
    EXPECT_EQ(r[1], 0.0);
    out.worst = std::max(out.worst, std::fabs(r[3] + r[2] - ke0 - e0) / (ke0 + e0));
    EXPECT_NEAR(r[0], r[3] - ke0, 1e-6 * (ke0 + e0));  // the spring's work is the KE gained
    out.y_span = std::max(out.y_span, std::fabs(r[4] - 0.05));
  }
  ::testing::Test::RecordProperty("worst_relative_energy_error", sci(out.worst));
  ::testing::Test::RecordProperty("omega_dt_squared", sci(out.wdt * out.wdt));
  return out;
}

// With the tether fixed (V = 0) a guided spring is conservative: the intruder
// swings about the wire line with KE + E_el constant to the velocity-Verlet
// shadow bound, W_spring = KE gained, and W_puller stays 0.
TEST(Guide, FixedTetherConservesEnergy) {
  const Swing sw = swing_with_fixed_tether("guide_energy", "guide 0.09 0.05 0.05");
  // velocity-Verlet: energy error O((w dt)^2) of the oscillation energy, not growing
  EXPECT_LT(sw.worst, sw.wdt * sw.wdt);
  EXPECT_GT(sw.y_span, 0.003);  // it really swung off the line (closed form: ~4.6 mm)
}

// tether3d on the line of the drag changes nothing: P - r is parallel to the axis and
// |P - r| = tether - x while the intruder stays behind the tether point.
TEST(Tether3d, OnTheAxisLineGivesTheSameTrajectory) {
  const double K = 1000.0, V = 0.1, dt = 1e-6;
  const int steps = 3000;
  Session a("t3d_line_off"), b("t3d_line_on");
  free_intruder(a, "k " + num(K) + " velocity " + num(V), dt, steps, "t3d_line_off.txt");
  free_intruder(b, "k " + num(K) + " velocity " + num(V) + " tether3d yes", dt, steps, "t3d_line_on.txt");
  const double worst = worst_relative_difference("t3d_line_off.txt", "t3d_line_on.txt");
  EXPECT_LT(worst, 1e-9);
}

// Off the line the force points at the moving tether point P = (tether, y0, z0):
// F = K (P - r), |F| = T = K |P - r| (the paper's "distance between the centroid and
// the tether point"). The grain is thrown sideways and upward while the tether runs
// ahead; after 2000 steps the force of the last step is checked against the closed
// form from the state it was evaluated at (no other force acts).
TEST(Tether3d, ForcePointsAtTheTetherPointWithKTimesTheDistance) {
  const double K = 2000.0, V = 0.3, dt = 1e-6;
  Session s("t3d_force");
  s.cmds(granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5));
  s.cmds({"timestep " + num(dt), "create_atoms 1 single 0.05 0.05 0.05",
          "set atom 1 diameter " + num(kD) + " density " + num(kRho), "group intr id 1",
          "velocity all set 0 0.4 0.3", "fix integr all nve/sphere",
          "fix pull intr virtual/spring k " + num(K) + " velocity " + num(V) + " tether 0.055 tether3d yes",
          "run 2000", "variable fx equal fx[1]", "variable fy equal fy[1]", "variable fz equal fz[1]",
          "variable x equal x[1]", "variable y equal y[1]", "variable z equal z[1]",
          "variable T equal f_pull[1]", "variable ext equal f_pull[2]", "variable P equal f_pull[3]",
          "run 0"});
  const double px = s.equal("P"), x = s.equal("x"), y = s.equal("y"), z = s.equal("z");
  EXPECT_NEAR(px, 0.055 + V * 2000 * dt, 1e-12);
  const double ux = px - x, uy = 0.05 - y, uz = 0.05 - z;
  const double L = std::sqrt(ux * ux + uy * uy + uz * uz);
  ASSERT_GT(std::fabs(uy), 1e-4);  // it really left the line (y moved ~0.8 mm)
  ASSERT_GT(std::fabs(uz), 1e-4);
  const double T = K * L;
  EXPECT_NEAR(s.equal("T"), T, 1e-10 * T);
  EXPECT_NEAR(s.equal("ext"), L, 1e-12);
  EXPECT_NEAR(s.equal("fx"), K * ux, 1e-10 * T);
  EXPECT_NEAR(s.equal("fy"), K * uy, 1e-10 * T);
  EXPECT_NEAR(s.equal("fz"), K * uz, 1e-10 * T);
}

// With the tether fixed (V = 0) the 3D spring is a central force: KE + E_el is
// constant to the velocity-Verlet shadow bound, W_spring is the KE gained, W_puller 0.
TEST(Tether3d, FixedTetherConservesEnergy) {
  const Swing sw = swing_with_fixed_tether("t3d_energy", "tether3d yes");
  EXPECT_LT(sw.worst, sw.wdt * sw.wdt);
  // F = K (P - r) is linear (zero rest length), so across the axis the grain
  // oscillates harmonically: y = y0 + (v_y / w) sin(w t), amplitude 0.24 mm
  EXPECT_NEAR(sw.y_span, 0.2 / sw.w, 0.01 * 0.2 / sw.w);
}

// With the tether moving, the work of each end is its own: W_spring (the spring on the
// intruder) equals the KE the intruder gains, and W_puller = KE + E_el, although the
// tether moves along x while the spring points off it (the core's integral of T ds alone
// would count the part of the tether's motion across the spring as work).
TEST(Tether3d, MovingTetherWorkIsTheKineticEnergyGained) {
  const double K = 1000.0, V = 0.2, dt = 5e-7;
  const int steps = 40000;
  Session s("t3d_work");
  s.cmds(granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5));
  s.cmds({"timestep " + num(dt), "create_atoms 1 single 0.03 0.05 0.05",
          "set atom 1 diameter " + num(kD) + " density " + num(kRho), "group intr id 1",
          "velocity all set 0 0.3 0.2", "fix integr all nve/sphere",
          "fix pull intr virtual/spring k " + num(K) + " velocity " + num(V) + " tether3d yes",
          "variable ws equal f_pull[6]", "variable wp equal f_pull[7]", "variable ee equal f_pull[8]",
          "variable ke equal 0.5*mass[1]*(vx[1]^2+vy[1]^2+vz[1]^2)", "variable yc equal y[1]",
          "fix out all print 1 \"${ws} ${wp} ${ee} ${ke} ${yc}\" file t3d_work.txt screen no title none",
          "run " + std::to_string(steps)});
  const auto rows = read_table("t3d_work.txt");
  ASSERT_EQ(rows.size(), static_cast<size_t>(steps));
  const double m = sphere_mass(kD, kRho);
  const double ke0 = 0.5 * m * (0.3 * 0.3 + 0.2 * 0.2);
  double worst_spring = 0.0, worst_puller = 0.0, scale = 0.0, y_span = 0.0;
  for (const auto &r : rows) scale = std::max(scale, r[3] + r[2]);
  for (const auto &r : rows) {
    worst_spring = std::max(worst_spring, std::fabs(r[0] - (r[3] - ke0)) / scale);
    worst_puller = std::max(worst_puller, std::fabs(r[1] - (r[3] - ke0 + r[2])) / scale);
    y_span = std::max(y_span, std::fabs(r[4] - 0.05));
  }
  const double w = std::sqrt(K / m), wdt = w * dt;
  RecordProperty("worst_relative_spring_work_error", sci(worst_spring));
  RecordProperty("worst_relative_puller_work_error", sci(worst_puller));
  EXPECT_LT(worst_spring, wdt * wdt);
  EXPECT_LT(worst_puller, wdt * wdt);
  // the spring pointed off the axis: y = y0 + (v_y / w) sin(w t) (F = K (P - r) is linear)
  EXPECT_NEAR(y_span, 0.3 / w, 0.01 * 0.3 / w);
}

// A restart carries tether3d's tether point: two runs of 2000 steps with a restart
// between them end where one run of 4000 steps does.
TEST(Tether3d, RestartContinuesTheSameTrajectory) {
  const double K = 1000.0, V = 0.2, dt = 1e-6;
  auto setup = [&](Session &s) {
    s.cmds(granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5));
    s.cmds({"timestep " + num(dt), "create_atoms 1 single 0.03 0.05 0.05",
            "set atom 1 diameter " + num(kD) + " density " + num(kRho), "group intr id 1",
            "velocity all set 0 0.3 0.2", "fix integr all nve/sphere",
            "fix pull intr virtual/spring k " + num(K) + " velocity " + num(V) + " tether3d yes"});
  };
  Session one("t3d_one");
  setup(one);
  one.cmds({"run 4000", "variable y equal y[1]", "variable ws equal f_pull[6]"});
  Session a("t3d_a");
  setup(a);
  a.cmds({"run 2000", "write_restart t3d.restart"});
  Session b("t3d_b");
  b.cmds(read_restart_commands("t3d.restart"));
  const auto pre = granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5);
  b.cmds(std::vector<std::string>(pre.begin() + 8, pre.end()));  // neighbor, materials, pair style
  b.cmds({"timestep " + num(dt), "group intr id 1", "fix integr all nve/sphere",
          "fix pull intr virtual/spring k " + num(K) + " velocity " + num(V) + " tether3d yes",
          "run 2000", "variable y equal y[1]", "variable ws equal f_pull[6]"});
  EXPECT_NEAR(b.equal("y"), one.equal("y"), 1e-12);
  EXPECT_NEAR(b.equal("ws"), one.equal("ws"), 1e-9 * std::fabs(one.equal("ws")));
}

// ramp TR: the tether accelerates uniformly from rest to V over TR, so it has
// moved V t^2 / (2 TR) at t < TR and V (t - TR / 2) after (the piston of the
// experiment does not reach its speed at once). Checked every step; and the
// work identity W_puller - W_spring = E_el still holds along the way.
TEST(Ramp, TetherFollowsTheUniformAcceleration) {
  const double K = 1000.0, V = 0.5, dt = 1e-6, ramp = 0.002;
  const int steps = 4000;
  Session s("ramp");
  s.cmds(granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5));
  s.cmds({"timestep " + num(dt), "create_atoms 1 single 0.05 0.05 0.05",
          "set atom 1 diameter " + num(kD) + " density " + num(kRho), "group intr id 1",
          "fix integr all nve/sphere",
          "fix pull intr virtual/spring k " + num(K) + " velocity " + num(V) + " ramp " + num(ramp),
          "variable xt equal f_pull[3]", "variable ws equal f_pull[6]", "variable wp equal f_pull[7]",
          "variable ee equal f_pull[8]",
          "fix out all print 1 \"${xt} ${ws} ${wp} ${ee}\" file ramp.txt screen no title none",
          "run " + std::to_string(steps)});
  const auto rows = read_table("ramp.txt");
  ASSERT_EQ(rows.size(), static_cast<size_t>(steps));
  double worst = 0.0, worst_identity = 0.0;
  for (size_t n = 0; n < rows.size(); n++) {
    const double t = (n + 1) * dt;
    const double travel = t < ramp ? V * t * t / (2 * ramp) : V * (t - ramp / 2);
    worst = std::max(worst, std::fabs(rows[n][0] - (0.05 + travel)));
    worst_identity = std::max(worst_identity, std::fabs(rows[n][2] - rows[n][1] - rows[n][3]));
  }
  RecordProperty("worst_tether_error_m", sci(worst));
  EXPECT_LT(worst, 1e-14);
  EXPECT_LT(worst_identity, 1e-13);
}
