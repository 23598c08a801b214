// liggghts-intruder as a process: bad input gives a one-line error naming the
// argument; a lost intruder stops the run; stock styles behave exactly as in
// Debian's liggghts; 1 and 2 MPI ranks give the same spring history.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "liggghts_session.h"
#include "process.h"

using intruder_test::granular_preamble;
using intruder_test::mpirun;
using intruder_test::read_table;
using intruder_test::run_command;
using intruder_test::write_lines;

namespace {

const std::string kDriver = INTRUDER_DRIVER;
const std::string kStock = INTRUDER_STOCK_LIGGGHTS;

// One resting grain (the intruder) and a deck ending in `lines`, then run 10.
std::vector<std::string> one_grain_deck(const std::string &group_line,
                                        const std::vector<std::string> &lines) {
  std::vector<std::string> d = granular_preamble("p p f", 0, 0.1, 0, 0.1, 0, 0.1, 0.5);
  d.insert(d.end(), {"timestep 1e-5", "create_atoms 1 single 0.05 0.05 0.05",
                     "set atom 1 diameter 0.01 density 2650", group_line,
                     "fix integr all nve/sphere"});
  d.insert(d.end(), lines.begin(), lines.end());
  d.push_back("run 10");
  return d;
}

// Runs a deck through the driver and expects an error containing `expected`.
void expect_error(const std::string &deck_name, const std::vector<std::string> &deck,
                  const std::string &expected) {
  write_lines(deck_name, deck);
  const auto r = run_command(kDriver + " -in " + deck_name + " -log none");
  EXPECT_NE(r.exit_code, 0) << deck_name;
  EXPECT_NE(r.output.find("ERROR: " + expected), std::string::npos)
      << deck_name << "\n" << r.output.substr(r.output.size() > 2000 ? r.output.size() - 2000 : 0);
}

struct BadInput {
  const char *name;
  const char *fix_args;   // after "fix pull intr virtual/spring"
  const char *expected;   // text the error must contain
};

void PrintTo(const BadInput &b, std::ostream *os) { *os << b.name; }

class SpringBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(SpringBadInput, ExitsWithAnErrorNamingTheArgument) {
  const BadInput &c = GetParam();
  expect_error(std::string("in.bad_") + c.name,
               one_grain_deck("group intr id 1", {std::string("fix pull intr virtual/spring ") + c.fix_args}),
               std::string("Fix virtual/spring: ") + c.expected);
}

INSTANTIATE_TEST_SUITE_P(
    Arguments, SpringBadInput,
    ::testing::Values(
        BadInput{"k_zero", "k 0 velocity 1", "k must be > 0 (N/m), got '0'"},
        BadInput{"k_negative", "k -5 velocity 1", "k must be > 0 (N/m), got '-5'"},
        BadInput{"k_text", "k stiff velocity 1", "k must be a number, got 'stiff'"},
        BadInput{"k_trailing", "k 1e3x velocity 1", "k must be a number, got '1e3x'"},
        BadInput{"no_k", "velocity 1", "missing keyword 'k'"},
        BadInput{"no_velocity", "k 100", "missing keyword 'velocity'"},
        BadInput{"velocity_text", "k 100 velocity fast",
                 "velocity must be a number (m/s), got 'fast'"},
        BadInput{"velocity_nan", "k 100 velocity nan",
                 "velocity must be a number (m/s), got 'nan'"},
        BadInput{"no_value", "k 100 velocity", "keyword 'velocity' needs a value"},
        BadInput{"axis", "k 100 velocity 1 axis w", "axis must be x, y or z, got 'w'"},
        BadInput{"unknown", "k 100 velocity 1 speed 3", "unknown keyword 'speed'"},
        BadInput{"tether", "k 100 velocity 1 tether here",
                 "tether must be 'auto' or a position (m), got 'here'"},
        BadInput{"cable", "k 100 velocity 1 cable maybe", "cable must be yes or no, got 'maybe'"},
        BadInput{"tmax", "k 100 velocity 1 tmax -3", "tmax must be a positive number (N), got '-3'"},
        BadInput{"ramp", "k 100 velocity 1 ramp -0.1", "ramp must be a time >= 0 (s), got '-0.1'"},
        BadInput{"guide_short", "k 100 velocity 1 guide 0.09 0.05",
                 "keyword 'guide' needs three coordinates GX GY GZ (m)"},
        BadInput{"guide_text", "k 100 velocity 1 guide 0.09 wall 0.05",
                 "guide y must be a number (m), got 'wall'"},
        BadInput{"guide_on_intruder", "k 100 velocity 1 guide 0.05 0.05 0.05",
                 "the intruder reached the guide point"},
        BadInput{"tether3d_word", "k 100 velocity 1 tether3d maybe",
                 "tether3d must be yes or no, got 'maybe'"},
        BadInput{"tether3d_and_guide", "k 100 velocity 1 tether3d yes guide 0.09 0.05 0.05",
                 "'guide' and 'tether3d yes' exclude each other"},
        // a resting grain pulled at 1 m/s by 100 N/m: |T| = 100 * 1e-5 * n after n steps of
        // 1e-5 s (the grain hardly moves), so tmax 1e-4 N is exceeded within the 10 steps
        BadInput{"tmax_exceeded", "k 100 velocity 1 tmax 1e-4", "|T| = "}),
    [](const ::testing::TestParamInfo<BadInput> &i) { return std::string(i.param.name); });

TEST(SpringErrors, EmptyGroup) {
  expect_error("in.bad_empty_group",
               one_grain_deck("group intr id 2", {"fix pull intr virtual/spring k 100 velocity 1"}),
               "Fix virtual/spring: group 'intr' has no atoms");
}

TEST(IntruderWorkErrors, BadInputNamesTheArgument) {
  const std::string spring = "fix pull intr virtual/spring k 100 velocity 1";
  const struct {
    const char *name;
    std::vector<std::string> lines;
    const char *expected;
  } cases[] = {
      {"no_spring", {spring, "compute w intr intruder/work"}, "missing keyword 'spring'"},
      {"unknown_fix", {spring, "compute w intr intruder/work spring nope"}, "no fix with ID 'nope'"},
      {"wrong_style",
       {spring, "compute w intr intruder/work spring integr"},
       "fix 'integr' is of style 'nve/sphere', not virtual/spring"},
      {"empty_group",
       {spring, "group none id 2", "compute w none intruder/work spring pull"},
       "group 'none' has no atoms"},
      {"work_value", {spring, "compute w intr intruder/work spring pull work total"},
       "work must be energy or literal, got 'total'"},
      {"audit_value", {spring, "compute w intr intruder/work spring pull audit maybe"},
       "audit must be yes or no, got 'maybe'"},
      {"unknown_keyword", {spring, "compute w intr intruder/work spring pull every 10"},
       "unknown keyword 'every'"},
      {"unknown_force",
       {spring, "fix push intr addforce 0.1 0 0", "compute w intr intruder/work spring pull",
        "thermo_style custom step c_w[1]"},
       "fix push (addforce) may add forces that are not contacts"},
      {"wall_without_store_force",
       {"fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0",
        spring, "compute w intr intruder/work spring pull", "thermo_style custom step c_w[1]"},
       "fix floor (wall/gran) needs the keyword 'store_force yes'"},
  };
  for (const auto &c : cases) {
    const std::string prefix = std::string("Compute intruder/work: ") + c.expected;
    expect_error(std::string("in.work_bad_") + c.name, one_grain_deck("group intr id 1", c.lines),
                 prefix);
  }
}

// The intruder is pulled out of a box with fixed walls: LIGGGHTS deletes the
// atom (thermo_modify lost ignore hides that from the thermo output); the fix
// must stop instead of pulling on a centre of mass of 0.
TEST(SpringErrors, LostIntruderStopsTheRun) {
  for (const std::string lost : {"error", "ignore"}) {  // LIGGGHTS 3.8 defaults to ignore
    std::vector<std::string> d = granular_preamble("f p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5);
    d.insert(d.end(), {"thermo_modify lost " + lost, "timestep 1e-5",
                       "create_atoms 1 single 0.05 0.05 0.05",
                       "set atom 1 diameter 0.01 density 2650", "group intr id 1",
                       "fix integr all nve/sphere",
                       "fix pull intr virtual/spring k 1000 velocity 5", "thermo 100000",
                       "run 20000"});
    write_lines("in.lost_" + lost, d);
    const auto r = run_command(kDriver + " -in in.lost_" + lost + " -log none");
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.output.find("ERROR: Fix virtual/spring: the intruder group has 0 of its 1 atom(s)"),
              std::string::npos)
        << lost << "\n"
        << r.output.substr(r.output.size() > 2000 ? r.output.size() - 2000 : 0);
  }
}

bool starts_with_step(const std::string &line) {
  const size_t a = line.find_first_not_of(' ');
  if (a == std::string::npos) return false;
  const size_t b = line.find(' ', a);
  const std::string token = line.substr(a, b == std::string::npos ? std::string::npos : b - a);
  return token.find_first_not_of("0123456789") == std::string::npos;
}

// Thermo rows (lines that start with a step number) between "Step" and "Loop time".
std::vector<std::string> thermo_lines(const std::string &out) {
  std::vector<std::string> lines;
  size_t pos = 0;
  bool in = false;
  while (pos < out.size()) {
    size_t end = out.find('\n', pos);
    if (end == std::string::npos) end = out.size();
    const std::string line = out.substr(pos, end - pos);
    if (line.find("Step") != std::string::npos) in = true;
    else if (line.rfind("Loop time", 0) == 0) in = false;
    else if (in && starts_with_step(line)) lines.push_back(line);
    pos = end + 1;
  }
  return lines;
}

// Runs `deck` with 1 and with 2 MPI ranks; each writes the table named by the
// deck's ${out} variable. Returns both tables (1 rank first).
std::pair<std::vector<std::vector<double>>, std::vector<std::vector<double>>> run_on_one_and_two_ranks(
    const std::string &name, const std::vector<std::string> &deck) {
  write_lines("in." + name, deck);
  for (int ranks : {1, 2}) {
    const std::string tag = name + std::to_string(ranks);
    const auto r = run_command(mpirun(ranks) + kDriver + " -in in." + name + " -var out " + tag +
                               ".txt -log " + tag + ".log");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    if (ranks == 2)
      EXPECT_NE(r.output.find("2 by 1 by 1 MPI processor grid"), std::string::npos) << r.output;
  }
  return {read_table(name + "1.txt"), read_table(name + "2.txt")};
}

// A bed poured with insert/pack onto a wall/gran plane, pulled with stock
// fix spring and pushed with fix addforce: Debian's liggghts and
// liggghts-intruder print identical thermo output.
TEST(Driver, StockStylesGiveIdenticalResults) {
  std::vector<std::string> d = granular_preamble("p p f", 0, 0.05, 0, 0.05, 0, 0.1, 0.36);
  d.insert(d.end(),
           {"timestep 2e-5", "fix grav all gravity 9.81 vector 0 0 -1",
            "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0",
            "region bed block 0 0.05 0 0.05 0 0.1 units box",
            "fix pts all particletemplate/sphere 15485863 atom_type 1 density constant 2650 "
            "radius constant 0.005",
            "fix pdd all particledistribution/discrete 15485867 1 pts 1.0",
            "fix ins all insert/pack seed 32452843 distributiontemplate pdd insert_every once "
            "overlapcheck yes all_in yes particles_in_region 60 region bed",
            "fix integr all nve/sphere", "thermo_style custom step atoms ke",
            "thermo_modify format float %20.15g", "run 1", "group one id 1", "group two id 2",
            "fix s1 one spring tether 10.0 0.04 NULL NULL 0.0", "fix push two addforce 0.002 0 0",
            "thermo_style custom step atoms ke f_s1 f_s1[1]", "thermo 500",
            "thermo_modify format float %20.15g", "run 3000"});
  write_lines("in.stock_styles", d);
  const auto a = run_command(kStock + " -in in.stock_styles -log none -screen stock.screen; cat stock.screen");
  const auto b = run_command(kDriver + " -in in.stock_styles -log none -screen driver.screen; cat driver.screen");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const auto ta = thermo_lines(a.output), tb = thermo_lines(b.output);
  ASSERT_EQ(ta.size(), 2u + 8u);  // run 1: steps 0, 1; run 3000: 1, 500, ..., 3000, 3001
  EXPECT_EQ(ta, tb);
  EXPECT_NE(a.output.find("1 atoms in group one"), std::string::npos);
  EXPECT_NE(ta.back().find(" 60 "), std::string::npos) << ta.back();  // no atom lost
}

// A free intruder pulled at 1 m/s across the periodic boundary at x = 0.1 m
// and across the boundary between the two ranks' subdomains (x = 0.05 m):
// 1 and 2 ranks give the same values, every step, to round-off.
TEST(Mpi, OneAndTwoRanksGiveTheSameSpringHistory) {
  std::vector<std::string> d = granular_preamble("p p p", 0, 0.1, 0, 0.1, 0, 0.1, 0.5);
  d.insert(d.begin() + 3, "processors * 1 1");  // before create_box
  d.insert(d.end(),
           {"timestep 1e-5", "create_atoms 1 single 0.08 0.05 0.05",
            "set atom 1 diameter 0.01 density 2650", "group intr id 1",
            "fix integr all nve/sphere", "fix pull intr virtual/spring k 1000 velocity 1",
            "variable T equal f_pull[1]", "variable x equal f_pull[4]",
            "variable v equal f_pull[5]", "variable ws equal f_pull[6]",
            "variable wp equal f_pull[7]", "variable xw equal x[1]",
            "fix out all print 1 \"${T} ${x} ${v} ${ws} ${wp} ${xw}\" file ${out} screen no "
            "title none",
            "run 9000"});
  const auto tables = run_on_one_and_two_ranks("mpi_free", d);
  const auto &a = tables.first, &b = tables.second;
  ASSERT_EQ(a.size(), 9000u);
  ASSERT_EQ(a.size(), b.size());
  // the intruder starts on rank 1 (x = 0.08), crosses the periodic boundary
  // onto rank 0 (wrapped x < 0.05) and then the subdomain boundary back onto
  // rank 1 (wrapped x > 0.05 with unwrapped x > 0.15)
  bool on_rank0_after_wrap = false, back_on_rank1 = false;
  for (const auto &row : a) {
    on_rank0_after_wrap |= (row[1] > 0.1 && row[5] < 0.05);
    back_on_rank1 |= (on_rank0_after_wrap && row[1] > 0.15 && row[5] > 0.05);
  }
  EXPECT_TRUE(on_rank0_after_wrap);
  EXPECT_TRUE(back_on_rank1);
  for (size_t n = 0; n < a.size(); n++)
    for (size_t c = 0; c < a[n].size(); c++)
      ASSERT_NEAR(a[n][c], b[n][c], 1e-12 * std::max(1e-12, std::fabs(a[n][c])))
          << "step " << n + 1 << " column " << c;
}

}  // namespace

namespace {

// The shipped example deck runs through the driver and its printed work
// balance W_puller - W_spring - E_el closes to round-off.
TEST(Driver, ExampleDeckRunsAndItsWorkBalanceCloses) {
  const std::string deck = std::string(INTRUDER_SOURCE_DIR) + "/fix_virtual_spring/in.virtual_spring";
  const auto r = run_command(kDriver + " -in " + deck + " -log example.log -screen example.screen");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto screen = run_command("cat example.screen").output;
  const size_t at = screen.find("virtual/spring: T = ");
  ASSERT_NE(at, std::string::npos) << screen;
  double t = 0, wp = 0, ws = 0, balance = 1;
  ASSERT_EQ(sscanf(screen.c_str() + at,
                   "virtual/spring: T = %lf N, W_puller = %lf J, W_spring = %lf J, "
                   "W_puller - W_spring - E_el = %lf J",
                   &t, &wp, &ws, &balance),
            4);
  EXPECT_GT(wp, 0.0);
  EXPECT_LT(std::fabs(balance), 1e-9 * wp);
  const auto series = read_table("spring.series");
  EXPECT_EQ(series.size(), 80u);  // 4000 steps, every 50
}

}  // namespace

namespace {

// compute intruder/work with the audit on, in a bed, on 1 and 2 ranks: the
// same values to round-off over the first 300 steps (after that the bed's
// chaos amplifies the different summation order of the two decompositions).
TEST(Mpi, IntruderWorkIsTheSameOnOneAndTwoRanks) {
  intruder_test::settle_small_bed("mpi_bed.bin");
  std::vector<std::string> d = intruder_test::read_small_bed("mpi_bed.bin", 2e-5, true);
  d.insert(d.begin() + 2, "processors * 1 1");  // before read_restart
  std::string values;
  for (int i = 1; i <= 26; i++) values += " ${w" + std::to_string(i) + "}";
  d.insert(d.end(), {"fix pull intr virtual/spring k 1000 velocity 0.5",
                     "compute w intr intruder/work spring pull audit yes readings yes"});
  for (int i = 1; i <= 26; i++)
    d.push_back("variable w" + std::to_string(i) + " equal c_w[" + std::to_string(i) + "]");
  d.insert(d.end(), {"fix out all print 1 \"" + values + "\" file ${out} screen no title none",
                     "run 300"});
  const auto tables = run_on_one_and_two_ranks("mpi_work", d);
  const auto &a = tables.first, &b = tables.second;
  ASSERT_EQ(a.size(), 300u);
  ASSERT_EQ(b.size(), 300u);
  ASSERT_GT(a.back()[3], 0.0);  // the intruder has grain contacts
  ASSERT_GT(a.back()[22], 0.0);  // and its dashpots have dissipated: the readings are not trivial
  // Each value relative to its largest magnitude over the run; the residual
  // (element 19) is a difference of terms the size of the puller's work, so
  // it is measured against that; its ratio to W_puller (20) is left out (it
  // divides two round-off-sized numbers at the start of the drag).
  auto column_scale = [&a](size_t c) {
    double scale = 0.0;
    for (const auto &row : a) scale = std::max(scale, std::fabs(row[c]));
    return scale;
  };
  double worst = 0.0;
  for (size_t c = 0; c < 26; c++) {  // 22-26: the F_intr readings
    if (c == 19) continue;
    const double scale = column_scale(c == 18 ? 11 : c);
    if (scale == 0.0) continue;
    for (size_t n = 0; n < a.size(); n++) worst = std::max(worst, std::fabs(a[n][c] - b[n][c]) / scale);
  }
  char text[32];
  snprintf(text, sizeof text, "%.3e", worst);
  RecordProperty("worst_relative_difference", text);
  EXPECT_LT(worst, 1e-11);
}

}  // namespace

namespace {

// compute force/chains shares only the strong contacts a walk can reach (rounds of
// one MPI_Allgather each) and the walk sorts its input: 1 and 2 ranks find the same
// chains (counts exactly, forces to round-off) while the intruder is dragged for
// 100 steps.
TEST(Mpi, ForceChainsAreTheSameOnOneAndTwoRanks) {
  intruder_test::settle_small_bed("mpi_chain_bed.bin");
  std::vector<std::string> d = intruder_test::read_small_bed("mpi_chain_bed.bin", 2e-5, false);
  d.insert(d.begin() + 2, "processors * 1 1");
  std::string values;
  for (int i = 1; i <= 10; i++) {
    d.push_back("variable c" + std::to_string(i) + " equal c_ch[" + std::to_string(i) + "]");
    values += " ${c" + std::to_string(i) + "}";
  }
  d.insert(d.end(), {"fix pull intr virtual/spring k 1000 velocity 0.5",
                     "compute ch all force/chains intruder intr",
                     "fix out all print 10 \"" + values + "\" file ${out} screen no title none",
                     "run 100"});
  const auto tables = run_on_one_and_two_ranks("mpi_chains", d);
  const auto &a = tables.first, &b = tables.second;
  ASSERT_EQ(a.size(), 10u);
  ASSERT_EQ(a.size(), b.size());
  double chains = 0;
  for (size_t n = 0; n < a.size(); n++) {
    chains += a[n][0];
    for (int c : {0, 1, 2, 6, 7, 8}) EXPECT_EQ(a[n][c], b[n][c]) << "row " << n << " column " << c + 1;
    for (int c : {3, 4, 5, 9})
      EXPECT_NEAR(a[n][c], b[n][c], 1e-10 * std::max(1.0, std::fabs(a[n][c])))
          << "row " << n << " column " << c + 1;
  }
  EXPECT_GT(chains, 0.0);
}

}  // namespace

namespace {

// The error command stops the run with status 1 and its message, with the
// variables in the quoted message substituted (as print does).
TEST(Driver, ErrorCommandStopsWithItsMessage) {
  write_lines("in.error_command", {"variable x equal 42", "print before",
                                   "error \"value ${x} and $(v_x*2) are too big\"", "print after"});
  const auto r = run_command(kDriver + " -in in.error_command -log none");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("ERROR: value 42 and 84 are too big"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("after"), std::string::npos);
}

}  // namespace
