// Strict parsing of command arguments (no LIGGGHTS types).
//
// LIGGGHTS' own force->numeric()/atof() accept "1e3abc" as 1000 or "abc" as 0;
// these helpers accept a token only when all of it is a finite number, so a
// style can name the bad argument instead of running on a silent default.
// `Keywords` is the one keyword/value loop of every style of the package.
#ifndef INTRUDER_PARSE_H
#define INTRUDER_PARSE_H

#include <cstdint>
#include <initializer_list>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace intruder {

// True and sets *out when the whole of `text` is a decimal number ([+-]digits[.digits][e[+-]digits])
// whose nearest double is finite: "0x10", "inf", "nan", " 1" and "1e999" are not; a subnormal
// ("1e-320") is, and so is a value that rounds to 0 ("1e-400").
bool parse_double(const char *text, double *out);

// True when `value` is subnormal (0 < |value| < DBL_MIN).
bool is_subnormal(double value);

// True and sets *out when the whole of `text` is a finite number > 0.
bool parse_positive(const char *text, double *out);

// True and sets *out when the whole of `text` is a base-10 integer in range.
bool parse_int64(const char *text, int64_t *out);

// True and sets *out when `text` is exactly "yes" (true) or "no" (false).
bool parse_yes_no(const char *text, bool *out);

// True and sets *axis to 0, 1, 2 when `text` is x, y or z.
bool parse_axis(const char *text, int *axis);

// 'text' in single quotes, for error messages that name an argument.
std::string quoted(const char *text);

// A bad argument: the message names the style, the keyword and the value.
class ParseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The keyword/value arguments of a style command, read once. Every keyword is
// known in advance with its number of values; an unknown keyword, a keyword
// without all of its values, or a keyword given twice (`k 1000 ... k 5`) is
// an error. The typed getters check the value and throw ParseError with
// "<style>: <keyword> must be <what>, got '<value>'". A style catches
// ParseError once and hands the message to error->all.
class Keywords {
 public:
  struct Spec {
    const char *name;
    int nvalues;             // values after the keyword (>= 1)
    const char *values_help; // for "keyword 'guide' needs <values_help>" (nullptr: "a value")
  };

  Keywords(std::string style, std::string usage, std::initializer_list<Spec> specs);

  // Reads arg[first .. narg); throws ParseError on an unknown, incomplete or repeated keyword.
  void parse(int narg, const char *const *arg, int first);

  bool has(const std::string &key) const;
  // The i-th value of `key` as given (the keyword must be present).
  const char *value(const std::string &key, int i = 0) const;

  double number(const std::string &key, int i = 0, const char *what = "a number") const;
  // > 0 and not subnormal
  double positive(const std::string &key, const char *what = "a positive number") const;
  // Throws ParseError when `v`, the value of `key`, is subnormal.
  void require_normal(const std::string &key, double v) const;
  int64_t integer(const std::string &key, const char *what = "an integer") const;
  bool yes_no(const std::string &key) const;
  int axis(const std::string &key) const;
  // The index of the value among `options` ("<key> must be a or b, got ...").
  int choice(const std::string &key, std::initializer_list<const char *> options) const;

  // Throws ParseError("<style>: <why>").
  [[noreturn]] void fail(const std::string &why) const;
  // Throws ParseError("<style>: <key> must be <what>, got '<value>'").
  [[noreturn]] void bad_value(const std::string &key, const char *what, int i = 0) const;

 private:
  std::string style_, usage_;
  std::vector<Spec> specs_;
  std::map<std::string, std::vector<const char *>> given_;
};

// Deterministic primality test for 64-bit integers (trial division by 6k±1).
bool is_prime(uint64_t n);

// The seed for packing number `index` (0, 1, 2, ...): the index-th prime
// greater than 10000. LIGGGHTS aborts on seeds that are not primes > 10000.
uint64_t seed_for_index(uint64_t index);

}  // namespace intruder

#endif
