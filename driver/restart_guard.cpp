#include "restart_guard.h"

#include <mpi.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "atom.h"
#include "domain.h"
#include "error.h"
#include "input.h"
#include "lammps.h"
#include "read_restart.h"
#include "universe.h"
#include "write_restart.h"

using LAMMPS_NS::LAMMPS;

namespace {

// Universe allocates its version string; install_restart_guard spells its "PUBLIC" so, in
// place, and the stock restart commands see it spelt as before
const char kPublic[] = "PUBLIC", kPatched[] = "Public";

void respell(LAMMPS *lmp, const char *from, const char *to) {
  char *version = lmp->universe->version;
  char *at = version ? strstr(version, from) : nullptr;
  if (at) memcpy(at, to, sizeof kPublic - 1);
}

// the check in progress on rank 0 (one at a time: a command runs on the main thread)
struct Check {
  bool running = false;
  bool aborts = false;       // the executable ends a failed check (restart_check_aborts)
  LAMMPS *run = nullptr;     // the run whose screen and log get the message
  std::string what;          // "read_restart FILE" / "write_restart FILE"
  std::string hint;          // what the failure most likely means
  std::string discard;       // a file to remove when the check fails (write_restart's FILE.part)
  char *text = nullptr;      // the reading's screen (open_memstream)
  size_t size = 0;
};
Check g_check;

// the original version string while a stock restart command runs
class OriginalVersion {
 public:
  explicit OriginalVersion(LAMMPS *lmp) : lmp_(lmp) {
    char *version = lmp->universe->version;
    patched_ = version && strstr(version, kPatched);
    if (patched_) respell(lmp, kPatched, kPublic);
  }
  ~OriginalVersion() {
    if (patched_) respell(lmp_, kPublic, kPatched);
  }

 private:
  LAMMPS *lmp_;
  bool patched_;
};

std::string free_space(const std::string &file) {
  std::string dir = file.find('/') == std::string::npos ? "." : file.substr(0, file.rfind('/'));
  if (dir.empty()) dir = "/";
  struct statvfs st;
  if (statvfs(dir.c_str(), &st) != 0) return "";
  const double bytes = static_cast<double>(st.f_bavail) * static_cast<double>(st.f_frsize);
  char text[128];
  snprintf(text, sizeof text, "its file system has %.0f bytes free", bytes);
  return text;
}

// The first atom of `lmp` (all local: one rank) that no run can continue from, or "".
std::string bad_atom(LAMMPS *lmp) {
  LAMMPS_NS::Atom *atom = lmp->atom;
  char msg[256];
  for (int i = 0; i < atom->nlocal; i++) {
    const char *what = nullptr;
    double value = 0.0;
    for (int d = 0; d < 3 && !what; d++) {
      if (!std::isfinite(atom->x[i][d])) what = "a position", value = atom->x[i][d];
      else if (!std::isfinite(atom->v[i][d])) what = "a velocity", value = atom->v[i][d];
      else if (atom->omega_flag && !std::isfinite(atom->omega[i][d]))
        what = "an angular velocity", value = atom->omega[i][d];
    }
    if (!what && atom->radius_flag && !(atom->radius[i] > 0.0 && std::isfinite(atom->radius[i])))
      what = "a radius", value = atom->radius[i];
    if (!what && atom->rmass_flag && !(atom->rmass[i] > 0.0 && std::isfinite(atom->rmass[i])))
      what = "a mass", value = atom->rmass[i];
    if (what) {
      snprintf(msg, sizeof msg, "atom %d (record %d of %d) has %s of %g: the file holds zeros or "
               "garbage where that atom should be", atom->tag ? atom->tag[i] : i + 1, i + 1,
               atom->nlocal, what, value);
      return msg;
    }
  }
  return "";
}

// Whether the file's atoms section (its end: per processor of the writing run an int n and n
// doubles, the atoms' records, each starting with its length in doubles) holds `natoms`
// records and ends exactly where the file does. LIGGGHTS' reader takes a file cut short
// without a word on one rank (the missing bytes read as whatever its buffer held), so this
// looks for the offset where such a section starts: a whole file has one, a file cut short
// none. "" when whole, else why not.
std::string atoms_section_problem(const char *file, long long natoms) {
  if (natoms <= 0) return "";
  FILE *f = std::fopen(file, "rb");
  if (!f) return std::string("cannot open it (") + strerror(errno) + ")";
  std::vector<unsigned char> data;
  unsigned char block[1 << 16];
  size_t got;
  while ((got = std::fread(block, 1, sizeof block, f)) > 0) data.insert(data.end(), block, block + got);
  std::fclose(f);
  const size_t size = data.size();
  auto walk = [&](size_t o) {  // the end of a whole section starting at o, or 0
    long long records = 0;
    for (long long chunks = 0; records < natoms && chunks < 1000000; chunks++) {
      int n = 0;
      if (o + sizeof n > size) return size_t(0);
      memcpy(&n, &data[o], sizeof n);
      o += sizeof n;
      if (n < 0 || static_cast<size_t>(n) > (size - o) / sizeof(double)) return size_t(0);
      const size_t end = o + static_cast<size_t>(n) * sizeof(double);
      while (o < end) {
        double length = 0.0;
        memcpy(&length, &data[o], sizeof length);
        if (!(length >= 1.0 && length <= 1e4 && length == std::floor(length))) return size_t(0);
        o += static_cast<size_t>(length) * sizeof(double);
        records++;
      }
      if (o != end) return size_t(0);
    }
    return records == natoms ? o : size_t(0);
  };
  for (size_t o = 0; o + sizeof(int) <= size; o++)
    if (walk(o) == size) return "";
  char msg[256];
  snprintf(msg, sizeof msg, "its %zu bytes end before the last of the %lld atom(s) its header declares: "
           "it is cut short", size, natoms);
  return msg;
}

// Rank 0 reads `file` (with the command's other arguments) in a LIGGGHTS of its own on
// MPI_COMM_SELF. Returns the atom count it holds, or -1 with *problem set. An error of
// LIGGGHTS inside the reading ends the run through restart_check_running().
long long read_back(LAMMPS *run, int narg, char **arg, const std::string &what,
                    const std::string &hint, std::string *problem, const std::string &discard = "") {
  g_check.running = true;
  g_check.discard = discard;
  g_check.run = run;
  g_check.what = what;
  g_check.hint = hint;
  g_check.text = nullptr;
  g_check.size = 0;
  FILE *capture = g_check.aborts ? open_memstream(&g_check.text, &g_check.size) : nullptr;
  const char *argv[] = {"liggghts-intruder", "-log", "none", "-screen", "none"};
  // a LIGGGHTS instance registers the granular styles in the library's one table again, and
  // says so on std::cerr for each of them ("Style collision detected"): nothing to report
  std::streambuf *cerr = std::cerr.rdbuf(nullptr);
  LAMMPS *sub = new LAMMPS(5, const_cast<char **>(argv), MPI_COMM_SELF);
  std::cerr.rdbuf(cerr);
  std::cerr.clear();
  sub->screen = capture ? capture : run->screen;
  sub->input->one("atom_style granular");
  {
    LAMMPS_NS::ReadRestart reader(sub);
    reader.command(narg, arg);
  }
  long long natoms = static_cast<long long>(sub->atom->natoms);
  if (sub->atom->nlocal != natoms) {
    *problem = "it holds " + std::to_string(sub->atom->nlocal) + " atoms of the " +
               std::to_string(natoms) + " its header declares";
  } else {
    *problem = atoms_section_problem(arg[0], natoms);
    if (problem->empty()) *problem = bad_atom(sub);
  }
  if (!problem->empty()) natoms = -1;
  if (!capture) sub->screen = nullptr;  // the run's own screen stays open
  delete sub;                           // closes the capture
  free(g_check.text);
  g_check.text = nullptr;
  g_check.running = false;
  return natoms;
}

bool readable(const char *file) {
  FILE *f = std::fopen(file, "rb");
  if (f) std::fclose(f);
  return f != nullptr;
}

std::vector<char *> with_file(int narg, char **arg, char *file) {
  std::vector<char *> out(arg, arg + narg);
  out[0] = file;
  return out;
}

}  // namespace

namespace intruder {

void install_restart_guard(LAMMPS *lmp) { respell(lmp, kPublic, kPatched); }

bool restart_check_running() { return g_check.running; }

void restart_check_aborts(bool on) { g_check.aborts = on; }

void report_restart_check() {
  if (!g_check.running || !g_check.run) return;
  std::fflush(nullptr);  // the capture's text and size are current after this
  std::string line = "the reading stopped";
  if (g_check.text) {
    const std::string text(g_check.text, g_check.size);
    size_t at = text.find("ERROR");
    if (at != std::string::npos) {
      line = text.substr(at, text.find('\n', at) - at);
      const size_t colon = line.find(": ");
      if (colon != std::string::npos) line = line.substr(colon + 2);
    }
  }
  if (!g_check.discard.empty()) std::remove(g_check.discard.c_str());  // room for the message
  const std::string msg = "ERROR: " + g_check.what + ": rank 0 could not read the file back: " + line +
                          (g_check.hint.empty() ? "" : "; " + g_check.hint) + "\n";
  LAMMPS *run = g_check.run;
  if (run->screen) fputs(msg.c_str(), run->screen);
  if (run->logfile) fputs(msg.c_str(), run->logfile);
  std::fflush(nullptr);
  g_check.running = false;
}

}  // namespace intruder

namespace LAMMPS_NS {

void CommandReadRestart::command(int narg, char **arg) {
  if (narg < 1 || strchr(arg[0], '*') || strchr(arg[0], '%')) {
    OriginalVersion v(lmp);
    ReadRestart(lmp).command(narg, arg);
    return;
  }
  // a file that does not open is LIGGGHTS' own "Cannot open restart file" (rank 0, at once;
  // under the patched version string: there is no file's version to compare it with)
  if (!readable(arg[0])) {
    ReadRestart(lmp).command(narg, arg);
    return;
  }
  int me = 0;
  MPI_Comm_rank(world, &me);
  char msg[1024] = "";
  int ok = 1;
  if (me == 0) {
    std::string problem;
    const std::string what = std::string("read_restart ") + arg[0];
    const long long n = read_back(lmp, narg, arg, what,
                                  "the file is damaged (cut short, or written by a run whose disk filled "
                                  "up): write it again", &problem);
    if (n < 0) {
      ok = 0;
      snprintf(msg, sizeof msg, "%s: %s: the file is damaged (cut short?): write it again", what.c_str(),
               problem.c_str());
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  if (!ok) error->all(FLERR, msg);
  OriginalVersion v(lmp);
  ReadRestart(lmp).command(narg, arg);
}

void CommandWriteRestart::command(int narg, char **arg) {
  if (narg < 1 || strchr(arg[0], '*') || strchr(arg[0], '%')) {
    OriginalVersion v(lmp);
    WriteRestart(lmp).command(narg, arg);
    return;
  }
  const std::string file = arg[0];
  const std::string folder = file.find('/') == std::string::npos ? "." : file.substr(0, file.rfind('/'));
  int me = 0;
  MPI_Comm_rank(world, &me);
  int writable = me == 0 ? access(folder.empty() ? "/" : folder.c_str(), W_OK | X_OK) == 0 : 1;
  MPI_Bcast(&writable, 1, MPI_INT, 0, world);
  if (!writable) {
    const std::string msg = "write_restart " + file + ": the folder " + folder +
                            " does not exist or is not writable";
    error->all(FLERR, msg.c_str());
  }
  std::string part = file + ".part";
  std::vector<char> part_name(part.begin(), part.end());
  part_name.push_back('\0');
  std::vector<char *> args = with_file(narg, arg, part_name.data());
  {
    OriginalVersion v(lmp);
    WriteRestart(lmp).command(narg, args.data());
  }
  char msg[1024] = "";
  int ok = 1;
  if (me == 0) {
    const std::string what = "write_restart " + file;
    const std::string space = free_space(file);
    const std::string hint = "the write was cut short (" + (space.empty() ? "a full disk?" : space) +
                             "); " + file + " was not written";
    std::string problem;
    const long long n = read_back(lmp, 1, args.data(), what, hint, &problem, part);
    if (n < 0 || n != static_cast<long long>(atom->natoms)) {
      ok = 0;
      if (n >= 0)
        problem = "it holds " + std::to_string(n) + " atoms of the " +
                  std::to_string(static_cast<long long>(atom->natoms)) + " written";
      snprintf(msg, sizeof msg, "%s: reading %s back: %s; %s", what.c_str(), part.c_str(),
               problem.c_str(), hint.c_str());
    } else if (std::rename(part.c_str(), file.c_str()) != 0) {
      ok = 0;
      snprintf(msg, sizeof msg, "%s: cannot rename %s to it (%s)", what.c_str(), part.c_str(),
               strerror(errno));
    }
    if (!ok) std::remove(part.c_str());
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  if (!ok) error->all(FLERR, msg);
}

}  // namespace LAMMPS_NS
