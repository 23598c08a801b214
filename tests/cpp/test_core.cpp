// The pure spring law, its work integrals and the argument parsers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "parse.h"
#include "virtual_spring_core.h"

using namespace intruder;

TEST(SpringLaw, TensionIsKTimesExtension) {
  SpringParams p;
  p.k = 2000.0;
  EXPECT_DOUBLE_EQ(spring_tension(p, 0.01), 20.0);
  EXPECT_DOUBLE_EQ(spring_tension(p, -0.01), -20.0);  // a spring pushes
  EXPECT_DOUBLE_EQ(spring_energy(p, -0.01), 0.1);
  p.cable = true;
  EXPECT_DOUBLE_EQ(spring_tension(p, 0.01), 20.0);
  EXPECT_EQ(spring_tension(p, -0.01), 0.0);  // a cable does not
  EXPECT_EQ(spring_energy(p, -0.01), 0.0);
}

TEST(SpringLaw, TetherMovesAtVelocity) {
  SpringParams p;
  p.k = 1.0;
  p.velocity = 0.25;
  SpringState s;
  s.tether = 1.0;
  spring_prime(p, s, 1.0);
  for (int i = 0; i < 1000; i++) spring_advance(p, s, 1e-3, 1.0);
  EXPECT_NEAR(s.tether, 1.25, 1e-12);
  EXPECT_NEAR(s.elapsed, 1.0, 1e-12);
  // intruder held fixed: no work on it; puller work = elastic energy
  EXPECT_EQ(s.w_spring, 0.0);
  EXPECT_NEAR(s.w_puller, 0.5 * 1.0 * 0.25 * 0.25, 1e-12);
}

// W_puller - W_spring = 1/2 K e^2 for any intruder path (trapezoid identity),
// to round-off that grows at most linearly with the number of additions.
TEST(SpringLaw, PullerWorkMinusSpringWorkIsElasticEnergyForAnyPath) {
  SpringParams p;
  p.k = 1e4;
  p.velocity = 2.0;
  SpringState s;
  s.tether = 0.0;
  spring_prime(p, s, 0.0);
  std::mt19937_64 rng(10007);
  std::normal_distribution<double> step(0.0, 1e-4);
  double x = 0.0;
  for (int i = 0; i < 100000; i++) {
    x += 2.0 * 1e-5 + step(rng);
    spring_advance(p, s, 1e-5, x);
    const double e = s.tether - x;
    const double eps = std::numeric_limits<double>::epsilon();
    ASSERT_NEAR(s.w_puller - s.w_spring, spring_energy(p, e),
                4 * eps * (i + 1) * (std::fabs(s.w_puller) + std::fabs(s.w_spring)));
  }
}

TEST(SpringLaw, PrimeDoesNotAccumulate) {
  SpringParams p;
  p.k = 10.0;
  p.velocity = 1.0;
  SpringState s;
  spring_prime(p, s, 0.0);
  spring_advance(p, s, 0.1, 0.05);
  const double ws = s.w_spring, wp = s.w_puller;
  // positions changed between runs (e.g. displace_atoms): the jump is not work
  EXPECT_DOUBLE_EQ(spring_prime(p, s, 0.5), 10.0 * (0.1 - 0.5));
  EXPECT_EQ(s.w_spring, ws);
  EXPECT_EQ(s.w_puller, wp);
}

TEST(Parse, DoubleAcceptsOnlyWholeFiniteNumbers) {
  double v = -1.0;
  EXPECT_TRUE(parse_double("20e3", &v));
  EXPECT_EQ(v, 20000.0);
  EXPECT_TRUE(parse_double("-0.25", &v));
  EXPECT_EQ(v, -0.25);
  for (const char *bad : {"", "fast", "1e3abc", "1,5", "nan", "inf", "1e999", " ", "0x10", "0X1p4",
                          " 1", "1 ", "+-1", "1e", "1e+", ".", "-", "infinity", "1.5.2"})
    EXPECT_FALSE(parse_double(bad, &v)) << bad;
  EXPECT_FALSE(parse_double(nullptr, &v));
  for (const char *good : {".5", "5.", "+2", "-.25e-1", "1E3"}) EXPECT_TRUE(parse_double(good, &v)) << good;
}

// a subnormal is a number (the nearest double to what was written), and so is a value that
// rounds to 0; Keywords::positive then refuses both with a message that says why
TEST(Parse, SubnormalsAreNumbersThatPositiveRefuses) {
  double v = -1.0;
  EXPECT_TRUE(parse_double("1e-320", &v));
  EXPECT_GT(v, 0.0);
  EXPECT_TRUE(is_subnormal(v));
  EXPECT_TRUE(parse_double("1e-400", &v));
  EXPECT_EQ(v, 0.0);
  EXPECT_FALSE(is_subnormal(2.3e-308));
  EXPECT_FALSE(is_subnormal(0.0));
  const char *args[] = {"fix", "1", "style", "k", "1e-320", "w", "1e-400"};
  intruder::Keywords kw("Fix x", "usage", {{"k", 1, nullptr}, {"w", 1, nullptr}});
  kw.parse(7, args, 3);
  try {
    kw.positive("k");
    ADD_FAILURE() << "a subnormal k was taken";
  } catch (const intruder::ParseError &e) {
    EXPECT_NE(std::string(e.what()).find("k = 1e-320 is below the smallest normal double"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(kw.positive("w"), intruder::ParseError);  // rounds to 0: not > 0
}

TEST(Parse, Int64) {
  int64_t v = 0;
  EXPECT_TRUE(parse_int64("-42", &v));
  EXPECT_EQ(v, -42);
  EXPECT_FALSE(parse_int64("4.2", &v));
  EXPECT_FALSE(parse_int64("99999999999999999999", &v));
}

TEST(Parse, PositiveAndYesNo) {
  double v = 0.0;
  EXPECT_TRUE(parse_positive("2.5", &v));
  EXPECT_EQ(v, 2.5);
  EXPECT_FALSE(parse_positive("0", &v));
  EXPECT_FALSE(parse_positive("-1", &v));
  EXPECT_FALSE(parse_positive("1x", &v));
  bool b = false;
  EXPECT_TRUE(parse_yes_no("yes", &b));
  EXPECT_TRUE(b);
  EXPECT_TRUE(parse_yes_no("no", &b));
  EXPECT_FALSE(b);
  EXPECT_FALSE(parse_yes_no("Yes", &b));
  EXPECT_FALSE(parse_yes_no("1", &b));
}

namespace {

// the message of the ParseError that `f` throws ("" if none)
template <class F>
std::string parse_error(F f) {
  try {
    f();
  } catch (const ParseError &e) {
    return e.what();
  }
  return "";
}

Keywords spring_keywords() {
  return Keywords("Fix s", "usage: ...", {{"k", 1, nullptr}, {"cable", 1, nullptr},
                                          {"guide", 3, "three coordinates"}});
}

}  // namespace

TEST(Keywords, ReadsEachKeywordOnceWithItsValues) {
  const char *args[] = {"ID", "grp", "s", "k", "1000", "guide", "1", "2", "3", "cable", "yes"};
  Keywords kw = spring_keywords();
  kw.parse(11, args, 3);
  EXPECT_EQ(kw.number("k"), 1000.0);
  EXPECT_EQ(kw.number("guide", 2), 3.0);
  EXPECT_TRUE(kw.yes_no("cable"));
  EXPECT_FALSE(kw.has("axis"));
}

TEST(Keywords, RefusesRepeatedUnknownAndIncompleteKeywords) {
  const char *twice[] = {"k", "1000", "cable", "no", "k", "5"};
  EXPECT_EQ(parse_error([&] { spring_keywords().parse(6, twice, 0); }),
            "Fix s: keyword 'k' is given twice (k 1000 ... k 5); give each keyword once");
  const char *unknown[] = {"k", "1", "speed", "3"};
  EXPECT_EQ(parse_error([&] { spring_keywords().parse(4, unknown, 0); }),
            "Fix s: unknown keyword 'speed'; usage: ...");
  const char *short_guide[] = {"guide", "1", "2"};
  EXPECT_EQ(parse_error([&] { spring_keywords().parse(3, short_guide, 0); }),
            "Fix s: keyword 'guide' needs three coordinates; usage: ...");
  const char *no_value[] = {"k"};
  EXPECT_EQ(parse_error([&] { spring_keywords().parse(1, no_value, 0); }),
            "Fix s: keyword 'k' needs a value; usage: ...");
}

TEST(Keywords, TypedValuesNameTheKeywordAndTheValue) {
  const char *args[] = {"k", "stiff", "cable", "maybe"};
  Keywords kw = spring_keywords();
  kw.parse(4, args, 0);
  EXPECT_EQ(parse_error([&] { kw.number("k"); }), "Fix s: k must be a number, got 'stiff'");
  EXPECT_EQ(parse_error([&] { kw.positive("k"); }), "Fix s: k must be a positive number, got 'stiff'");
  EXPECT_EQ(parse_error([&] { kw.yes_no("cable"); }), "Fix s: cable must be yes or no, got 'maybe'");
  EXPECT_EQ(parse_error([&] { kw.choice("cable", {"a", "b", "c"}); }),
            "Fix s: cable must be a, b or c, got 'maybe'");
  EXPECT_EQ(parse_error([&] { kw.value("guide"); }), "Fix s: missing keyword 'guide'; usage: ...");
}

TEST(Seeds, AreTheIndexedPrimesAboveTenThousand) {
  EXPECT_EQ(seed_for_index(0), 10007u);
  EXPECT_EQ(seed_for_index(1), 10009u);
  EXPECT_EQ(seed_for_index(2), 10037u);
  uint64_t prev = 10000;
  for (uint64_t i = 0; i < 200; i++) {
    const uint64_t s = seed_for_index(i);
    EXPECT_GT(s, prev);
    EXPECT_TRUE(is_prime(s));
    for (uint64_t c = prev + 1; c < s; c++) EXPECT_FALSE(is_prime(c));  // none skipped
    prev = s;
  }
  EXPECT_FALSE(is_prime(1));
  EXPECT_TRUE(is_prime(2));
  EXPECT_FALSE(is_prime(10001));  // 73 * 137
}
