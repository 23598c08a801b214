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
#include "process.h"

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

namespace {

const std::string kDriver = INTRUDER_DRIVER;

// The small bed dragged for `steps` steps on `ranks` ranks with the chains
// evaluated every 10 steps and `verify yes` (every evaluation also walks
// every contact gathered on rank 0, the serial reference, and stops the run
// on any difference); returns the 16 vector elements every 10 steps.
std::vector<std::vector<double>> drag_with_verify(int ranks, int steps) {
  std::vector<std::string> d = intruder_test::read_small_bed("mpi_chain_bed.bin", 2e-5, false);
  d.insert(d.begin() + 2, "processors * * 1");  // 4 ranks: 2 by 2 by 1
  std::string values;
  for (int i = 1; i <= 16; i++) {
    d.push_back("variable c" + std::to_string(i) + " equal c_ch[" + std::to_string(i) + "]");
    values += " ${c" + std::to_string(i) + "}";
  }
  d.insert(d.end(), {"fix pull intr virtual/spring k 1000 velocity 0.5",
                     "compute ch all force/chains intruder intr every 10 verify yes",
                     "fix out all print 10 \"" + values + "\" file ${out} screen no title none",
                     "run " + std::to_string(steps)});
  const std::string tag = "chains_verify" + std::to_string(ranks);
  intruder_test::write_lines("in." + tag, d);
  const auto r = intruder_test::run_command(intruder_test::mpirun(ranks) + kDriver + " -in in." + tag +
                                            " -var out " + tag + ".txt -log " + tag + ".log -screen " +
                                            tag + ".screen");
  const auto log = intruder_test::run_command("cat " + tag + ".log");
  EXPECT_EQ(r.exit_code, 0) << r.output << log.output.substr(log.output.size() > 3000 ? log.output.size() - 3000 : 0);
  const auto screen = intruder_test::run_command("cat " + tag + ".screen");
  EXPECT_EQ(screen.output.find("ERROR"), std::string::npos) << screen.output;
  EXPECT_EQ(screen.output.find("verify: step"), std::string::npos) << screen.output;
  if (ranks == 2) EXPECT_NE(log.output.find("2 by 1 by 1 MPI processor grid"), std::string::npos);
  if (ranks == 4) EXPECT_NE(log.output.find("2 by 2 by 1 MPI processor grid"), std::string::npos);
  return intruder_test::read_table(tag + ".txt");
}

}  // namespace

// The distributed evaluation against the serial walk, inside LIGGGHTS: on 1,
// 2 and 4 ranks (oversubscribed) every evaluation of a 300-step drag equals
// the serial walk on the same contacts bit for bit (verify yes stops the run
// otherwise). Across rank counts the dynamics differ at round-off only, so
// over the first 100 steps the counts agree exactly. The walk read only the
// strong contacts it can reach (fewer than the strong network) and on 2 and 4
// ranks they came from more than one round.
TEST(ForceChains, DistributedEqualsSerialWalkOnOneTwoAndFourRanks) {
  intruder_test::settle_small_bed("mpi_chain_bed.bin");
  std::vector<std::vector<std::vector<double>>> runs;
  for (int ranks : {1, 2, 4}) runs.push_back(drag_with_verify(ranks, 300));
  for (const auto &t : runs) ASSERT_EQ(t.size(), 30u);
  double chains = 0, gathered = 0, strong = 0, rounds = 0;
  for (size_t n = 0; n < 30; n++) {
    chains += runs[0][n][0];
    gathered += runs[0][n][11];
    strong += runs[0][n][8];
    rounds += runs[2][n][10];
    if (n < 10)
      for (size_t k = 1; k < runs.size(); k++)
        for (int c : {0, 1, 2, 6, 7, 8}) EXPECT_EQ(runs[k][n][c], runs[0][n][c]) << "row " << n << " column " << c + 1;
  }
  RecordProperty("gathered_per_strong", sci(gathered / strong));
  RecordProperty("rounds_mean_4ranks", sci(rounds / 30));
  EXPECT_GT(chains, 30.0);
  EXPECT_LT(gathered, strong);
  EXPECT_GT(rounds / 30, 1.0);
}

// A bad verify value names itself (run as a separate process: LIGGGHTS exits).
TEST(ForceChains, BadVerifyValueIsNamed) {
  intruder_test::settle_small_bed("mpi_chain_bed.bin");
  std::vector<std::string> d = intruder_test::read_small_bed("mpi_chain_bed.bin", 2e-5, false);
  d.push_back("compute ch all force/chains intruder intr verify maybe");
  intruder_test::write_lines("in.chains_bad_verify", d);
  const auto r = intruder_test::run_command(kDriver + " -in in.chains_bad_verify -log chains_bad_verify.log "
                                            "-screen chains_bad_verify.screen");
  const auto screen = intruder_test::run_command("cat chains_bad_verify.screen");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(screen.output.find("verify must be yes or no, got 'maybe'"), std::string::npos) << screen.output;
}

namespace {

// The small bed dragged for 300 steps on `ranks` ranks; `chains` are the
// compute lines, `values` the fix print columns (every 10 steps).
std::vector<std::vector<double>> drag_rows(int ranks, const std::string &tag,
                                           const std::vector<std::string> &chains, const std::string &values) {
  std::vector<std::string> d = intruder_test::read_small_bed("mpi_chain_bed.bin", 2e-5, false);
  d.insert(d.begin() + 2, "processors * * 1");
  d.push_back("fix pull intr virtual/spring k 1000 velocity 0.5");
  d.insert(d.end(), chains.begin(), chains.end());
  d.insert(d.end(), {"compute pr all pressure thermo_temp", "variable xi equal xcm(intr,x)",
                     "variable vi equal vcm(intr,x)", "variable ke equal ke", "variable pr equal c_pr",
                     "fix out all print 10 \"" + values + "\" file ${out} screen no title none", "run 300"});
  intruder_test::write_lines("in." + tag, d);
  const auto r = intruder_test::run_command(intruder_test::mpirun(ranks) + kDriver + " -in in." + tag +
                                            " -var out " + tag + ".txt -log " + tag + ".log -screen " + tag +
                                            ".screen");
  const auto screen = intruder_test::run_command("cat " + tag + ".screen");
  EXPECT_EQ(r.exit_code, 0) << screen.output;
  return intruder_test::read_table(tag + ".txt");
}

}  // namespace

// contacts recompute (the default: a dry run of the step's own pair
// evaluation, contact_tap.h) gives the contact forces of LIGGGHTS'
// per-contact store bit for bit, during a drag (velocities and sliding
// contacts: the damping and the Coulomb cap enter), on 1 and 2 ranks; and
// the dry run leaves the simulation as it was: the intruder's x and v, the
// kinetic energy and the pressure (the pair's virial) are bit for bit those
// of the same drag without any chain compute.
TEST(ForceChains, RecomputedContactsAreTheStoredOnesBitForBitAndLeaveTheRunAlone) {
  intruder_test::settle_small_bed("mpi_chain_bed.bin");
  std::string both;
  for (int i = 1; i <= 10; i++) both += " ${a" + std::to_string(i) + "} ${b" + std::to_string(i) + "}";
  std::vector<std::string> chains = {"compute a all force/chains intruder intr every 10 contacts store",
                                     "compute b all force/chains intruder intr every 10"};
  for (int i = 1; i <= 10; i++)
    for (const char *c : {"a", "b"})
      chains.push_back(std::string("variable ") + c + std::to_string(i) + " equal c_" + c + "[" +
                       std::to_string(i) + "]");
  const std::string state = "${xi} ${vi} ${ke} ${pr}";
  for (int ranks : {1, 2}) {
    const auto with = drag_rows(ranks, "tap_both" + std::to_string(ranks), chains, state + both);
    const auto without = drag_rows(ranks, "tap_none" + std::to_string(ranks), {}, state);
    ASSERT_EQ(with.size(), 30u);
    ASSERT_EQ(without.size(), 30u);
    double strong = 0;
    for (size_t n = 0; n < 30; n++) {
      for (int c = 0; c < 4; c++) EXPECT_EQ(with[n][c], without[n][c]) << ranks << " ranks, row " << n << ", state " << c;
      for (int i = 0; i < 10; i++)
        EXPECT_EQ(with[n][4 + 2 * i + 1], with[n][4 + 2 * i]) << ranks << " ranks, row " << n << ", element " << i + 1;
      strong += with[n][4 + 2 * 8];
    }
    EXPECT_GT(strong / 30, 50.0);  // a real network was compared (~200 strong contacts)
    EXPECT_GT(with[29][0], with[0][0] + 5e-4);  // and the intruder was dragged (1.1 mm; the tether 3 mm)
  }
}

// contacts: a bad value names itself; a compute pair/gran/local already
// holding the pair style's only slot is named (separate processes: LIGGGHTS exits).
TEST(ForceChains, BadContactsValueAndATakenPairLocalSlotAreNamed) {
  intruder_test::settle_small_bed("mpi_chain_bed.bin");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"compute ch all force/chains intruder intr contacts sometimes",
       "contacts must be recompute or store, got 'sometimes'"},
      {"compute pgl all pair/gran/local id force\ncompute ch all force/chains intruder intr",
       "the granular pair style serves one compute pair/gran/local and another one holds it"}};
  int k = 0;
  for (const auto &c : cases) {
    std::vector<std::string> d = intruder_test::read_small_bed("mpi_chain_bed.bin", 2e-5, false);
    d.push_back(c.first);
    const std::string tag = "chains_contacts_bad" + std::to_string(k++);
    intruder_test::write_lines("in." + tag, d);
    const auto r = intruder_test::run_command(kDriver + " -in in." + tag + " -log " + tag + ".log -screen " + tag +
                                              ".screen");
    const auto screen = intruder_test::run_command("cat " + tag + ".screen");
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(screen.output.find(c.second), std::string::npos) << screen.output;
  }
}
