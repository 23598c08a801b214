// Strict parsing of command arguments (no LIGGGHTS types).
//
// LIGGGHTS' own force->numeric()/atof() accept "1e3abc" as 1000 or "abc" as 0;
// these helpers accept a token only when all of it is a finite number, so a
// style can name the bad argument instead of running on a silent default.
#ifndef INTRUDER_PARSE_H
#define INTRUDER_PARSE_H

#include <cstdint>
#include <string>

namespace intruder {

// True and sets *out when the whole of `text` is a finite floating-point number.
bool parse_double(const char *text, double *out);

// True and sets *out when the whole of `text` is a base-10 integer in range.
bool parse_int64(const char *text, int64_t *out);

// True and sets *axis to 0, 1, 2 when `text` is x, y or z.
bool parse_axis(const char *text, int *axis);

// 'text' in single quotes, for error messages that name an argument.
std::string quoted(const char *text);

// Deterministic primality test for 64-bit integers (trial division by 6k±1).
bool is_prime(uint64_t n);

// The seed for packing number `index` (0, 1, 2, ...): the index-th prime
// greater than 10000. LIGGGHTS aborts on seeds that are not primes > 10000.
uint64_t seed_for_index(uint64_t index);

}  // namespace intruder

#endif
