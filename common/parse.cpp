#include "parse.h"

#include <cerrno>
#include <cfloat>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace intruder {

namespace {

// [+-] digits [. digits] [e|E [+-] digits], or [+-] . digits [...]: a decimal number and
// nothing else (strtod alone also takes hexadecimal 0x10, inf, nan and leading blanks)
bool is_decimal(const char *s) {
  if (*s == '+' || *s == '-') ++s;
  int digits = 0;
  while (*s >= '0' && *s <= '9') ++s, ++digits;
  if (*s == '.') {
    ++s;
    while (*s >= '0' && *s <= '9') ++s, ++digits;
  }
  if (digits == 0) return false;
  if (*s == 'e' || *s == 'E') {
    ++s;
    if (*s == '+' || *s == '-') ++s;
    if (!(*s >= '0' && *s <= '9')) return false;
    while (*s >= '0' && *s <= '9') ++s;
  }
  return *s == '\0';
}

}  // namespace

bool parse_double(const char *text, double *out) {
  if (text == nullptr || !is_decimal(text)) return false;
  // strtod's ERANGE means overflow (HUGE_VAL: refused) or underflow: a subnormal, or a value
  // that rounds to 0, is still the nearest double to the number written, and is taken
  const double value = std::strtod(text, nullptr);
  if (!std::isfinite(value)) return false;
  *out = value;
  return true;
}

bool is_subnormal(double value) { return value != 0.0 && std::fabs(value) < DBL_MIN; }

bool parse_positive(const char *text, double *out) {
  double value = 0.0;
  if (!parse_double(text, &value) || !(value > 0.0)) return false;
  *out = value;
  return true;
}

bool parse_int64(const char *text, int64_t *out) {
  if (text == nullptr || *text == '\0' || std::isspace(static_cast<unsigned char>(*text))) return false;
  char *end = nullptr;
  errno = 0;
  const long long value = std::strtoll(text, &end, 10);
  if (end == text || *end != '\0' || errno == ERANGE) return false;
  *out = static_cast<int64_t>(value);
  return true;
}

bool parse_axis(const char *text, int *axis) {
  if (text == nullptr || text[0] == '\0' || text[1] != '\0') return false;
  if (text[0] < 'x' || text[0] > 'z') return false;
  *axis = text[0] - 'x';
  return true;
}

bool parse_yes_no(const char *text, bool *out) {
  if (text == nullptr) return false;
  if (std::strcmp(text, "yes") == 0) *out = true;
  else if (std::strcmp(text, "no") == 0) *out = false;
  else return false;
  return true;
}

std::string quoted(const char *text) { return std::string("'") + (text ? text : "") + "'"; }

// -- Keywords -----------------------------------------------------------------

Keywords::Keywords(std::string style, std::string usage, std::initializer_list<Spec> specs)
    : style_(std::move(style)), usage_(std::move(usage)), specs_(specs) {}

void Keywords::fail(const std::string &why) const { throw ParseError(style_ + ": " + why); }

void Keywords::bad_value(const std::string &key, const char *what, int i) const {
  fail(key + " must be " + what + ", got " + quoted(value(key, i)));
}

void Keywords::parse(int narg, const char *const *arg, int first) {
  given_.clear();
  int iarg = first;
  while (iarg < narg) {
    const char *key = arg[iarg];
    const Spec *spec = nullptr;
    for (const Spec &s : specs_)
      if (std::strcmp(s.name, key) == 0) spec = &s;
    if (spec == nullptr) fail("unknown keyword " + quoted(key) + "; " + usage_);
    if (iarg + spec->nvalues >= narg)
      fail("keyword " + quoted(key) + " needs " +
           (spec->values_help ? spec->values_help : "a value") + "; " + usage_);
    if (given_.count(key)) {
      const auto &old = given_.at(key);
      fail("keyword " + quoted(key) + " is given twice (" + key + " " + old[0] + " ... " + key +
           " " + arg[iarg + 1] + "); give each keyword once");
    }
    std::vector<const char *> values(arg + iarg + 1, arg + iarg + 1 + spec->nvalues);
    given_[key] = values;
    iarg += 1 + spec->nvalues;
  }
}

bool Keywords::has(const std::string &key) const { return given_.count(key) != 0; }

const char *Keywords::value(const std::string &key, int i) const {
  const auto it = given_.find(key);
  if (it == given_.end() || i < 0 || i >= static_cast<int>(it->second.size()))
    fail("missing keyword " + quoted(key.c_str()) + "; " + usage_);
  return it->second[i];
}

double Keywords::number(const std::string &key, int i, const char *what) const {
  double v = 0.0;
  if (!parse_double(value(key, i), &v)) bad_value(key, what, i);
  return v;
}

double Keywords::positive(const std::string &key, const char *what) const {
  double v = 0.0;
  if (!parse_positive(value(key), &v)) bad_value(key, what);
  require_normal(key, v);
  return v;
}

void Keywords::require_normal(const std::string &key, double v) const {
  if (is_subnormal(v))
    fail(key + " = " + value(key) + " is below the smallest normal double (2.2e-308), where "
         "arithmetic loses its precision: no physical quantity of this package is that small");
}

int64_t Keywords::integer(const std::string &key, const char *what) const {
  int64_t v = 0;
  if (!parse_int64(value(key), &v)) bad_value(key, what);
  return v;
}

bool Keywords::yes_no(const std::string &key) const {
  bool v = false;
  if (!parse_yes_no(value(key), &v)) bad_value(key, "yes or no");
  return v;
}

int Keywords::axis(const std::string &key) const {
  int a = 0;
  if (!parse_axis(value(key), &a)) bad_value(key, "x, y or z");
  return a;
}

int Keywords::choice(const std::string &key, std::initializer_list<const char *> options) const {
  const char *v = value(key);
  int index = 0;
  std::string what;
  for (const char *o : options) {
    if (std::strcmp(o, v) == 0) return index;
    what += (index == 0 ? "" : (index + 1 == static_cast<int>(options.size()) ? " or " : ", "));
    what += o;
    ++index;
  }
  bad_value(key, what.c_str());
}

bool is_prime(uint64_t n) {
  if (n < 2) return false;
  if (n % 2 == 0) return n == 2;
  if (n % 3 == 0) return n == 3;
  for (uint64_t d = 5; d <= n / d; d += 6)
    if (n % d == 0 || n % (d + 2) == 0) return false;
  return true;
}

uint64_t seed_for_index(uint64_t index) {
  uint64_t candidate = 10000;
  uint64_t found = 0;
  for (;;) {
    ++candidate;
    if (is_prime(candidate)) {
      if (found == index) return candidate;
      ++found;
    }
  }
}

}  // namespace intruder
