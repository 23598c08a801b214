// The strong-force-chain walk; the rules are stated in force_chain_walk.h.
//
// Outline of find_force_chains():
//   1. check the parameters and every contact (throw std::invalid_argument);
//   2. number the grains 0..N-1 in increasing id order and build the contact
//      graph in compressed-row form, each grain's neighbours sorted by id;
//   3. mean |F| (an exact sum, ExactSum), strong flags;
//   4. repeat walks from the intruder until q > loop_factor * M, keeping the
//      unique chains (keyed by their grain sequence) in discovery order;
//   5. classes, mean length and the two F_SF sums.
// Cost: O(C) for C contacts when atom ids are dense (the LIGGGHTS case: a
// direct id -> index table), O(C log C) otherwise, plus O(q * chain length *
// coordination) for the walks.
#include "force_chain_walk.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace intruder {

namespace {

// Shortest representation that reads back to the same double ("nan", "inf").
std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

[[noreturn]] void bad(const std::string &what) {
  throw std::invalid_argument("force chain walk: " + what);
}

void check_params(const ForceChainParams &p) {
  if (!(std::isfinite(p.strong_factor) && p.strong_factor >= 0.0))
    bad("strong_factor f = " + num(p.strong_factor) + " must be finite and >= 0");
  if (!(p.theta_deg > 0.0 && p.theta_deg <= 180.0))
    bad("theta = " + num(p.theta_deg) + " degrees is outside (0, 180]");
  if (!(std::isfinite(p.loop_factor) && p.loop_factor >= 1.0))
    bad("loop_factor = " + num(p.loop_factor) + " must be finite and >= 1");
  if (p.short_min < 1) bad("short_min = " + std::to_string(p.short_min) + " must be >= 1");
  if (p.long_min < p.short_min)
    bad("long_min = " + std::to_string(p.long_min) + " must be >= short_min = " +
        std::to_string(p.short_min));
  if (p.axis < 0 || p.axis > 2) bad("axis = " + std::to_string(p.axis) + " must be 0, 1 or 2");
  if (p.max_loops < 0)
    bad("max_loops = " + std::to_string(p.max_loops) + " must be >= 0 (0: no cap)");
}

const char *const component[3] = {"x", "y", "z"};

std::string where(const Contact &c, std::size_t i) {
  return "contact " + std::to_string(i) + " (ids " + std::to_string(c.id1) + ", " +
         std::to_string(c.id2) + ")";
}

void check_contact(const Contact &c, std::size_t i) {
  if (c.id1 == c.id2) bad(where(c, i) + " joins grain " + std::to_string(c.id1) + " to itself");
  for (int d = 0; d < 3; d++) {
    if (!std::isfinite(c.branch[d]))
      bad(where(c, i) + " has branch vector " + component[d] + " = " + num(c.branch[d]));
    if (!std::isfinite(c.force[d]))
      bad(where(c, i) + " has force " + component[d] + " = " + num(c.force[d]));
  }
  if (c.branch[0] == 0.0 && c.branch[1] == 0.0 && c.branch[2] == 0.0)
    bad(where(c, i) + " has a zero-length branch vector");
}

double norm3(const double v[3]) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

// One end of a contact as seen from a grain: the neighbour and the direction.
struct HalfEdge {
  std::int32_t nbr;       // grain index of the neighbour (index order == id order)
  std::uint32_t contact;  // input index of the contact
  bool forward;           // true: this grain is id1, the walk goes id1 -> id2
};

// Contact graph in compressed-row form: the half-edges of grain g are
// edge[start[g] .. start[g+1]), sorted by neighbour.
struct Graph {
  std::vector<std::int64_t> id;      // id of grain g, increasing
  std::vector<std::size_t> start;    // shape (N+1)
  std::vector<HalfEdge> edge;        // shape (2C)
  std::int32_t find(std::int64_t atom_id) const {
    const auto it = std::lower_bound(id.begin(), id.end(), atom_id);
    return (it != id.end() && *it == atom_id) ? static_cast<std::int32_t>(it - id.begin()) : -1;
  }
};

// Grain index of both ends of every contact, grains numbered in increasing
// id order.  Direct table when the ids are dense (max - min small compared
// with the number of ends), sort + binary search otherwise.  Both give the
// same numbering.  `index` is scratch for the table.
void number_grains(const Contact *c, std::size_t n, Graph &g, std::vector<std::int32_t> &end,
                   std::vector<std::int32_t> &index) {
  g.id.clear();
  end.resize(2 * n);
  if (n == 0) return;
  std::int64_t lo = c[0].id1, hi = c[0].id1;
  for (std::size_t i = 0; i < n; i++) {
    lo = std::min({lo, c[i].id1, c[i].id2});
    hi = std::max({hi, c[i].id1, c[i].id2});
  }
  const std::uint64_t range = static_cast<std::uint64_t>(hi) - static_cast<std::uint64_t>(lo);
  if (range < 8 * static_cast<std::uint64_t>(n) + 1024) {
    index.assign(range + 1, -1);
    for (std::size_t i = 0; i < n; i++) {
      index[static_cast<std::uint64_t>(c[i].id1) - static_cast<std::uint64_t>(lo)] = 0;
      index[static_cast<std::uint64_t>(c[i].id2) - static_cast<std::uint64_t>(lo)] = 0;
    }
    std::int32_t next = 0;
    for (std::uint64_t k = 0; k <= range; k++)
      if (index[k] == 0) {
        index[k] = next++;
        g.id.push_back(static_cast<std::int64_t>(static_cast<std::uint64_t>(lo) + k));
      }
    for (std::size_t i = 0; i < n; i++) {
      end[2 * i] = index[static_cast<std::uint64_t>(c[i].id1) - static_cast<std::uint64_t>(lo)];
      end[2 * i + 1] = index[static_cast<std::uint64_t>(c[i].id2) - static_cast<std::uint64_t>(lo)];
    }
  } else {
    g.id.reserve(2 * n);
    for (std::size_t i = 0; i < n; i++) {
      g.id.push_back(c[i].id1);
      g.id.push_back(c[i].id2);
    }
    std::sort(g.id.begin(), g.id.end());
    g.id.erase(std::unique(g.id.begin(), g.id.end()), g.id.end());
    for (std::size_t i = 0; i < n; i++) {
      end[2 * i] = g.find(c[i].id1);
      end[2 * i + 1] = g.find(c[i].id2);
    }
  }
}

// `end`, `index` and `fill` are scratch.
void build_graph(const Contact *c, std::size_t n, Graph &g, std::vector<std::int32_t> &end,
                 std::vector<std::int32_t> &index, std::vector<std::size_t> &fill) {
  number_grains(c, n, g, end, index);
  const std::size_t ngrains = g.id.size();
  g.start.assign(ngrains + 1, 0);
  for (std::size_t k = 0; k < 2 * n; k++) g.start[end[k] + 1]++;
  for (std::size_t v = 0; v < ngrains; v++) g.start[v + 1] += g.start[v];
  g.edge.resize(2 * n);
  fill.assign(g.start.begin(), g.start.end() - 1);
  for (std::size_t i = 0; i < n; i++) {
    const auto ci = static_cast<std::uint32_t>(i);
    g.edge[fill[end[2 * i]]++] = HalfEdge{end[2 * i + 1], ci, true};
    g.edge[fill[end[2 * i + 1]]++] = HalfEdge{end[2 * i], ci, false};
  }
  // Canonical neighbour order; a pair given twice shows up as equal neighbours.
  for (std::size_t v = 0; v < ngrains; v++) {
    const auto first = g.edge.begin() + g.start[v], last = g.edge.begin() + g.start[v + 1];
    std::sort(first, last, [](const HalfEdge &a, const HalfEdge &b) { return a.nbr < b.nbr; });
    for (auto it = first; it + 1 < last; ++it)
      if (it->nbr == (it + 1)->nbr) {
        const std::size_t a = std::min(it->contact, (it + 1)->contact);
        const std::size_t b = std::max(it->contact, (it + 1)->contact);
        bad("contacts " + std::to_string(a) + " and " + std::to_string(b) +
            " both join grains " + std::to_string(g.id[v]) + " and " +
            std::to_string(g.id[it->nbr]) + " (a pair may appear once)");
      }
  }
}

// The walk's angle test: the step along branch bu (length lu) may be followed
// by the step along sw * bw (sw = +-1 orients w relative to u; length lw) when cos(angle) = u.w / (|u| |w|) >= cos(theta),
// computed without the division.  One function for the walk and the frontier,
// so both decide every turn alike.
inline bool turn_within(const double *bu, double lu, const double *bw, double sw, double lw,
                        double cos_theta) {
  const double dot = sw * (bu[0] * bw[0] + bu[1] * bw[1] + bu[2] * bw[2]);
  return dot >= cos_theta * (lu * lw);
}

struct SequenceHash {
  std::size_t operator()(const std::vector<std::int32_t> &s) const {
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the grain indices
    for (const std::int32_t v : s) {
      h ^= static_cast<std::uint32_t>(v);
      h *= 1099511628211ull;
    }
    return static_cast<std::size_t>(h);
  }
};

// cos(theta) for the continuation test, exact at the right angles.
double cos_degrees(double theta) {
  if (theta == 90.0) return 0.0;
  if (theta == 180.0) return -1.0;
  const double pi = 3.14159265358979323846;
  return std::cos(theta * pi / 180.0);
}

}  // namespace

struct ForceChainWorkspace::Buffers {
  Graph g;
  std::vector<std::int32_t> end, index, path;
  std::vector<std::size_t> fill, first_step, steps, candidates;
  std::vector<double> magnitude, length;
  std::vector<char> strong, in_chain, in_union;
  std::unordered_set<std::vector<std::int32_t>, SequenceHash> seen;
};

ForceChainWorkspace::ForceChainWorkspace() : buffers(new Buffers) {}
ForceChainWorkspace::~ForceChainWorkspace() = default;

std::size_t ForceChainWorkspace::bytes() const {
  const Buffers &b = *buffers;
  auto cap = [](const auto &v) { return v.capacity() * sizeof(v[0]); };
  return cap(b.g.id) + cap(b.g.start) + cap(b.g.edge) + cap(b.end) + cap(b.index) + cap(b.path) +
         cap(b.fill) + cap(b.first_step) + cap(b.steps) + cap(b.candidates) + cap(b.magnitude) +
         cap(b.length) + cap(b.strong) + cap(b.in_chain) + cap(b.in_union) +
         b.seen.bucket_count() * sizeof(void *);
}

std::uint32_t pick_uniform(std::mt19937_64 &rng, std::uint32_t k) {
  if (k == 0) throw std::invalid_argument("pick_uniform: k = 0 (no candidate to pick)");
  std::uint64_t m = (rng() >> 32) * static_cast<std::uint64_t>(k);
  auto low = static_cast<std::uint32_t>(m);
  if (low < k) {
    const std::uint32_t reject_below = static_cast<std::uint32_t>(0u - k) % k;  // 2^32 mod k
    while (low < reject_below) {
      m = (rng() >> 32) * static_cast<std::uint64_t>(k);
      low = static_cast<std::uint32_t>(m);
    }
  }
  return static_cast<std::uint32_t>(m >> 32);
}

ChainClass classify_chain(std::size_t n_contacts, const ForceChainParams &p) {
  if (n_contacts >= static_cast<std::size_t>(p.long_min)) return ChainClass::Long;
  if (n_contacts >= static_cast<std::size_t>(p.short_min)) return ChainClass::Short;
  return ChainClass::Under;
}

void minimum_image(const double xi[3], const double xj[3], const double box_length[3],
                   const bool periodic[3], double branch[3]) {
  for (int d = 0; d < 3; d++) {
    if (!std::isfinite(xi[d]) || !std::isfinite(xj[d]))
      throw std::invalid_argument(std::string("minimum_image: non-finite position ") +
                                  component[d] + " (" + num(xi[d]) + ", " + num(xj[d]) + ")");
    double r = xj[d] - xi[d];
    if (periodic[d]) {
      const double len = box_length[d];
      if (!(std::isfinite(len) && len > 0.0))
        throw std::invalid_argument(std::string("minimum_image: periodic box length ") +
                                    component[d] + " = " + num(len) + " must be finite and > 0");
      r -= len * std::round(r / len);
    }
    branch[d] = r;
  }
}

ForceChainResult find_force_chains(const Contact *contacts, std::size_t n,
                                   const ForceChainParams &p) {
  ForceChainWorkspace workspace;
  return find_force_chains(contacts, n, p, workspace);
}

namespace {

void check_input(const Contact *contacts, std::size_t n, const ForceChainParams &p) {
  check_params(p);
  if (n > 0 && contacts == nullptr) bad("null contact array with n = " + std::to_string(n));
  if (n > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 2))
    bad("too many contacts (" + std::to_string(n) + ")");
  for (std::size_t i = 0; i < n; i++) check_contact(contacts[i], i);
}

// Steps 4-5 of the outline, on the graph, lengths and strong flags in `b`;
// res.mean_force, strong_threshold and n_strong are set by the caller.
void walk_and_collect(const Contact *contacts, std::size_t n, const ForceChainParams &p,
                      ForceChainWorkspace::Buffers &b, ForceChainResult &res) {
  const Graph &g = b.g;
  const auto ngrains = static_cast<std::int32_t>(g.id.size());
  const std::vector<double> &length = b.length;
  const std::vector<char> &strong = b.strong;

  const std::int32_t intruder = g.find(p.intruder_id);
  std::vector<std::size_t> &first_step = b.first_step;  // half-edges of the intruder's strong contacts
  first_step.clear();
  if (intruder >= 0)
    for (std::size_t e = g.start[intruder]; e < g.start[intruder + 1]; e++)
      if (strong[g.edge[e].contact]) first_step.push_back(e);

  const double cos_theta = cos_degrees(p.theta_deg);
  const bool any_angle = p.theta_deg == 180.0;
  std::mt19937_64 rng(p.seed);
  std::vector<char> &in_chain = b.in_chain;
  in_chain.assign(ngrains, 0);
  std::vector<std::int32_t> &path = b.path;        // grain indices, intruder first
  std::vector<std::size_t> &steps = b.steps;       // half-edge of every step
  std::vector<std::size_t> &candidates = b.candidates;
  auto &seen = b.seen;
  seen.clear();

  auto pick = [&](const std::vector<std::size_t> &from) {
    return from.size() == 1 ? from[0]
                            : from[pick_uniform(rng, static_cast<std::uint32_t>(from.size()))];
  };

  auto walk = [&]() {
    path.assign(1, intruder);
    steps.clear();
    if (first_step.empty()) return;
    in_chain[intruder] = 1;
    std::size_t e = pick(first_step);
    for (;;) {
      const HalfEdge &h = g.edge[e];
      steps.push_back(e);
      path.push_back(h.nbr);
      in_chain[h.nbr] = 1;
      // u = x_b - x_a of the arrival contact, oriented along the walk
      const double *bu = contacts[h.contact].branch;
      const double su = h.forward ? 1.0 : -1.0;
      const double lu = length[h.contact];
      candidates.clear();
      for (std::size_t k = g.start[h.nbr]; k < g.start[h.nbr + 1]; k++) {
        const HalfEdge &w = g.edge[k];
        if (!strong[w.contact] || in_chain[w.nbr]) continue;
        if (!any_angle && !turn_within(bu, lu, contacts[w.contact].branch, w.forward ? su : -su,
                                       length[w.contact], cos_theta))
          continue;
        candidates.push_back(k);
      }
      if (candidates.empty()) break;
      e = pick(candidates);
    }
    for (const std::int32_t v : path) in_chain[v] = 0;
  };

  std::vector<char> &in_union = b.in_union;
  in_union.assign(n, 0);
  std::int64_t q = 0;
  do {
    walk();
    ++q;
    if (!steps.empty() && seen.insert(path).second) {
      ForceChain chain;
      chain.ids.reserve(path.size());
      for (const std::int32_t v : path) chain.ids.push_back(g.id[v]);
      for (const std::size_t e : steps) {
        const HalfEdge &h = g.edge[e];
        const double *f = contacts[h.contact].force;
        const double s = h.forward ? 1.0 : -1.0;
        chain.contact.push_back(h.contact);
        chain.force.push_back({s * f[0], s * f[1], s * f[2]});
        res.f_sf_per_chain += s * f[p.axis];
        if (!in_union[h.contact]) {
          in_union[h.contact] = 1;
          res.f_sf_union += s * f[p.axis];
        }
      }
      res.chains.push_back(std::move(chain));
    }
    if (p.max_loops > 0 && q >= p.max_loops &&
        !(static_cast<double>(q) > p.loop_factor * static_cast<double>(res.chains.size()))) {
      res.hit_max_loops = true;
      break;
    }
  } while (!(static_cast<double>(q) > p.loop_factor * static_cast<double>(res.chains.size())));

  res.loops = q;
  res.n_unique = res.chains.size();
  std::size_t total = 0;
  for (const ForceChain &c : res.chains) {
    total += c.size();
    switch (classify_chain(c.size(), p)) {
      case ChainClass::Under: res.n_under++; break;
      case ChainClass::Short: res.n_short++; break;
      case ChainClass::Long: res.n_long++; break;
    }
  }
  res.mean_length = res.n_unique ? static_cast<double>(total) / static_cast<double>(res.n_unique) : 0.0;
}

void lengths_and_magnitudes(const Contact *contacts, std::size_t n, ForceChainWorkspace::Buffers &b) {
  b.magnitude.resize(n);
  b.length.resize(n);
  for (std::size_t i = 0; i < n; i++) {
    b.magnitude[i] = force_magnitude(contacts[i]);
    b.length[i] = norm3(contacts[i].branch);
  }
}

}  // namespace

ForceChainResult find_force_chains(const Contact *contacts, std::size_t n,
                                   const ForceChainParams &p, ForceChainWorkspace &workspace) {
  check_input(contacts, n, p);
  ForceChainWorkspace::Buffers &b = *workspace.buffers;
  build_graph(contacts, n, b.g, b.end, b.index, b.fill);
  lengths_and_magnitudes(contacts, n, b);

  // Strong contacts: |F| > f * mean|F|, the sum exact (independent of the order).
  ForceChainResult res;
  ExactSum sum;
  for (std::size_t i = 0; i < n; i++) sum.add(b.magnitude[i]);
  res.mean_force = n > 0 ? sum.value() / static_cast<double>(n) : 0.0;
  res.strong_threshold = p.strong_factor * res.mean_force;
  b.strong.resize(n);
  for (std::size_t i = 0; i < n; i++) {
    b.strong[i] = b.magnitude[i] > res.strong_threshold;
    res.n_strong += b.strong[i];
  }
  walk_and_collect(contacts, n, p, b, res);
  return res;
}

ForceChainResult find_force_chains_strong(const Contact *contacts, std::size_t n,
                                          const ForceChainParams &p, double mean_force,
                                          std::size_t n_strong, ForceChainWorkspace &workspace) {
  check_input(contacts, n, p);
  if (!(std::isfinite(mean_force) && mean_force >= 0.0))
    bad("mean force " + num(mean_force) + " must be finite and >= 0");
  if (n_strong < n)
    bad("n_strong = " + std::to_string(n_strong) + " is below the " + std::to_string(n) +
        " strong contacts given");
  ForceChainWorkspace::Buffers &b = *workspace.buffers;
  build_graph(contacts, n, b.g, b.end, b.index, b.fill);
  lengths_and_magnitudes(contacts, n, b);
  ForceChainResult res;
  res.mean_force = mean_force;
  res.strong_threshold = p.strong_factor * mean_force;
  res.n_strong = n_strong;
  for (std::size_t i = 0; i < n; i++)
    if (!(b.magnitude[i] > res.strong_threshold))
      bad(where(contacts[i], i) + " has |F| = " + num(b.magnitude[i]) +
          " N, not above the strong threshold " + num(res.strong_threshold) + " N");
  b.strong.assign(n, 1);
  walk_and_collect(contacts, n, p, b, res);
  return res;
}

// ---------------------------------------------------------------- ExactSum

void ExactSum::clear() {
  for (std::int64_t &l : limb) l = 0;
  pending_ = 0;
}

void ExactSum::add(double v) {
  if (!(std::isfinite(v) && v >= 0.0))
    throw std::invalid_argument("ExactSum: term " + num(v) + " is not finite and >= 0");
  if (v == 0.0) return;
  // v = m 2^(pos - 1074) from the bits: normal numbers carry the hidden bit,
  // subnormals (biased exponent 0) have pos = 0
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  const int biased = static_cast<int>(bits >> 52) & 0x7ff;
  std::uint64_t m = bits & ((std::uint64_t{1} << 52) - 1);
  int pos = 0;
  if (biased > 0) {
    m |= std::uint64_t{1} << 52;
    pos = biased - 1;
  }
  const int k = pos / 32, s = pos % 32;
  const unsigned __int128 t = static_cast<unsigned __int128>(m) << s;  // < 2^85
  limb[k] += static_cast<std::int64_t>(static_cast<std::uint64_t>(t) & 0xffffffffu);
  limb[k + 1] += static_cast<std::int64_t>(static_cast<std::uint64_t>(t >> 32) & 0xffffffffu);
  limb[k + 2] += static_cast<std::int64_t>(static_cast<std::uint64_t>(t >> 64));
  if (++pending_ >= (std::int64_t{1} << 30)) normalize();
}

void ExactSum::add(const ExactSum &o) {
  ExactSum copy = o;
  copy.normalize();
  normalize();
  for (int k = 0; k < kLimbs; k++) limb[k] += copy.limb[k];
  pending_ = 2;
  normalize();
}

void ExactSum::normalize() {
  std::int64_t carry = 0;
  for (int k = 0; k < kLimbs; k++) {
    const std::int64_t v = limb[k] + carry;
    limb[k] = v & 0xffffffff;
    carry = v >> 32;  // the limbs are never negative
  }
  if (carry != 0) limb[kLimbs - 1] += carry << 32;  // beyond any double: value() gives inf
  pending_ = 0;
}

double ExactSum::value() const {
  ExactSum n = *this;
  n.normalize();
  int top = kLimbs - 1;
  while (top >= 0 && n.limb[top] == 0) top--;
  if (top < 0) return 0.0;
  // the top three limbs (96 bits, > 53 + 2), from the highest down
  double v = 0.0;
  for (int k = top; k >= 0 && k > top - 3; k--)
    v += std::ldexp(static_cast<double>(n.limb[k]), 32 * k - 1074);
  return v;
}

// ---------------------------------------------------------- StrongFrontier

struct StrongFrontier::Data {
  std::int64_t intruder = 0;
  double cos_theta = 0.0;
  bool any_angle = false;
  std::vector<Contact> contacts;
  std::vector<double> length;
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> at;  // contacts at a grain
  std::unordered_set<std::int64_t> expanded;
  std::vector<std::int64_t> frontier;
  std::vector<std::uint64_t> queue;
  std::unordered_set<std::uint64_t> visited;  // state = contact << 1 | forward
};

StrongFrontier::StrongFrontier() : data(new Data) {}
StrongFrontier::~StrongFrontier() = default;

void StrongFrontier::reset(std::int64_t intruder_id, double theta_deg) {
  if (!(theta_deg > 0.0 && theta_deg <= 180.0))
    bad("theta = " + num(theta_deg) + " degrees is outside (0, 180]");
  Data &d = *data;
  d.intruder = intruder_id;
  d.cos_theta = cos_degrees(theta_deg);
  d.any_angle = theta_deg == 180.0;
  d.contacts.clear();
  d.length.clear();
  for (auto &kv : d.at) kv.second.clear();
  d.expanded.clear();
  d.frontier.clear();
}

void StrongFrontier::add(const Contact &c) {
  Data &d = *data;
  check_contact(c, d.contacts.size());
  if (d.contacts.size() >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 2))
    bad("too many contacts in the frontier");
  const auto idx = static_cast<std::uint32_t>(d.contacts.size());
  d.contacts.push_back(c);
  d.length.push_back(norm3(c.branch));
  d.at[c.id1].push_back(idx);
  d.at[c.id2].push_back(idx);
}

void StrongFrontier::expanded(std::int64_t id) { data->expanded.insert(id); }

const std::vector<Contact> &StrongFrontier::contacts() const { return data->contacts; }

std::size_t StrongFrontier::states() const { return data->visited.size(); }

std::size_t StrongFrontier::bytes() const {
  const Data &d = *data;
  return d.contacts.capacity() * sizeof(Contact) + d.length.capacity() * sizeof(double) +
         d.frontier.capacity() * sizeof(std::int64_t) + d.queue.capacity() * sizeof(std::uint64_t) +
         (d.at.bucket_count() + d.expanded.bucket_count() + d.visited.bucket_count()) * sizeof(void *);
}

const std::vector<std::int64_t> &StrongFrontier::next() {
  Data &d = *data;
  d.frontier.clear();
  d.visited.clear();
  d.queue.clear();
  if (!d.expanded.count(d.intruder)) {
    d.frontier.push_back(d.intruder);
    return d.frontier;
  }
  static const std::vector<std::uint32_t> none;
  auto at = [&](std::int64_t id) -> const std::vector<std::uint32_t> & {
    const auto it = d.at.find(id);
    return it == d.at.end() ? none : it->second;
  };
  auto push = [&](std::uint32_t c, bool forward) {
    const std::uint64_t s = (static_cast<std::uint64_t>(c) << 1) | (forward ? 1u : 0u);
    if (d.visited.insert(s).second) d.queue.push_back(s);
  };
  for (const std::uint32_t c : at(d.intruder)) push(c, d.contacts[c].id1 == d.intruder);
  std::vector<std::int64_t> heads;
  for (std::size_t qi = 0; qi < d.queue.size(); qi++) {
    const auto c = static_cast<std::uint32_t>(d.queue[qi] >> 1);
    const bool forward = d.queue[qi] & 1u;
    const Contact &u = d.contacts[c];
    const std::int64_t tail = forward ? u.id1 : u.id2, head = forward ? u.id2 : u.id1;
    // a grain whose contacts are not all known yet is asked for; the walk's
    // states still go on through the contacts of it that are known (each is a
    // real strong contact, so every grain reached is one a walk can enter)
    if (!d.expanded.count(head)) d.frontier.push_back(head);
    const double su = forward ? 1.0 : -1.0;
    for (const std::uint32_t c2 : at(head)) {
      if (c2 == c) continue;
      const Contact &w = d.contacts[c2];
      const bool forward2 = w.id1 == head;
      if ((forward2 ? w.id2 : w.id1) == tail) continue;
      if (!d.any_angle && !turn_within(u.branch, d.length[c], w.branch, forward2 ? su : -su,
                                       d.length[c2], d.cos_theta))
        continue;
      push(c2, forward2);
    }
  }
  std::sort(d.frontier.begin(), d.frontier.end());
  d.frontier.erase(std::unique(d.frontier.begin(), d.frontier.end()), d.frontier.end());
  return d.frontier;
}

void look_ahead(StrongFrontier &ahead, const StrongFrontier &known, std::int64_t intruder_id,
                double theta_deg, const std::vector<std::int64_t> &expanded,
                const std::vector<std::int64_t> &request, std::vector<Contact> &send,
                const std::function<void(std::int64_t)> &share_own) {
  ahead.reset(intruder_id, theta_deg);
  for (const Contact &c : known.contacts()) ahead.add(c);
  for (const Contact &c : send) ahead.add(c);
  for (const std::int64_t id : expanded) ahead.expanded(id);
  for (const std::int64_t id : request) ahead.expanded(id);
  std::vector<std::int64_t> ids;
  for (;;) {
    ids = ahead.next();  // a copy: next() reuses its buffer
    if (ids.empty()) return;
    const std::size_t before = send.size();
    for (const std::int64_t id : ids) share_own(id);
    for (std::size_t k = before; k < send.size(); k++) ahead.add(send[k]);
    for (const std::int64_t id : ids) ahead.expanded(id);
  }
}

}  // namespace intruder
