#include "parse.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace intruder {

bool parse_double(const char *text, double *out) {
  if (text == nullptr || *text == '\0') return false;
  char *end = nullptr;
  errno = 0;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0' || errno == ERANGE || !std::isfinite(value)) return false;
  *out = value;
  return true;
}

bool parse_int64(const char *text, int64_t *out) {
  if (text == nullptr || *text == '\0') return false;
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

std::string quoted(const char *text) { return std::string("'") + (text ? text : "") + "'"; }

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
