/* ----------------------------------------------------------------------
   The ONE place that registers this package's styles into libliggghts.

   Debian ships LIGGGHTS 3.8.0 prebuilt; a style compiled outside its source
   tree is normally added by regenerating style_fix.h and relinking. 3.8 has
   no plugin command, and the maps that Modify::add_fix() / add_compute()
   search are private members:
       std::map<std::string,FixCreator>     *Modify::fix_map;
       std::map<std::string,ComputeCreator> *Modify::compute_map;
   The same holds for Input::command_map (for the `error` command).
   C++ waives access checking for names used in the template arguments of an
   explicit instantiation ([temp.spec.general]/6 in C++20, [temp.explicit]/12
   in C++17). The instantiation below stores &Modify::fix_map in a friend
   function, which is the only route by which this file (and nothing else)
   reads the maps. Every other access goes through public LIGGGHTS API.

   If a future libliggghts-dev renames these members or changes their type,
   the explicit instantiations stop compiling: a build error, never a silent
   runtime failure.
------------------------------------------------------------------------- */

#include "style_registry.h"

#include <cstdio>
#include <map>
#include <string>

#include "error.h"
#include "input.h"
#include "lammps.h"
#include "modify.h"

#include "command_error.h"
#include "restart_guard.h"

#include "compute_force_chains.h"
#include "contact_tap.h"
#include "compute_intruder_window.h"
#include "compute_intruder_work.h"
#include "fix_intruder_work.h"
#include "fix_virtual_spring.h"

using LAMMPS_NS::Compute;
using LAMMPS_NS::Fix;
using LAMMPS_NS::Input;
using LAMMPS_NS::LAMMPS;
using LAMMPS_NS::Modify;

namespace {

// The creator signatures spelled out as in modify.h (its typedefs are private).
using FixCreatorFn = Fix *(*)(LAMMPS *, int, char **);
using ComputeCreatorFn = Compute *(*)(LAMMPS *, int, int, char **);
using CommandCreatorFn = void (*)(LAMMPS *, int, char **);
using FixMap = std::map<std::string, FixCreatorFn>;
using CommandMap = std::map<std::string, CommandCreatorFn>;
using ComputeMap = std::map<std::string, ComputeCreatorFn>;

struct FixMapTag {
  using type = FixMap *Modify::*;
  friend type member_pointer(FixMapTag);
};
struct ComputeMapTag {
  using type = ComputeMap *Modify::*;
  friend type member_pointer(ComputeMapTag);
};

struct CommandMapTag {
  using type = CommandMap *Input::*;
  friend type member_pointer(CommandMapTag);
};

template <typename Tag, typename Tag::type Member>
struct PrivateMember {
  friend typename Tag::type member_pointer(Tag) { return Member; }
};

template struct PrivateMember<FixMapTag, &Modify::fix_map>;
template struct PrivateMember<ComputeMapTag, &Modify::compute_map>;
template struct PrivateMember<CommandMapTag, &Input::command_map>;

template <typename T>
Fix *create_fix(LAMMPS *lmp, int narg, char **arg) {
  return new T(lmp, narg, arg);
}

template <typename T>
Compute *create_compute(LAMMPS *lmp, int iarg, int narg, char **arg) {
  return new T(lmp, iarg, narg, arg);
}

template <typename T>
void run_command(LAMMPS *lmp, int narg, char **arg) {
  T command(lmp);
  command.command(narg, arg);
}

struct FixEntry {
  const char *name;
  FixCreatorFn create;
  bool internal;  // made by a compute of this package, not by an input script
};

const FixEntry kFixes[] = {
    {"virtual/spring", &create_fix<LAMMPS_NS::FixVirtualSpring>, false},
    {"intruder/work/state", &create_fix<LAMMPS_NS::FixIntruderWork>, true},
    {"contact/tap", &create_fix<LAMMPS_NS::FixContactTap>, true},
};

struct ComputeEntry {
  const char *name;
  ComputeCreatorFn create;
};

const ComputeEntry kComputes[] = {
    {"intruder/work", &create_compute<LAMMPS_NS::ComputeIntruderWork>},
    {"force/chains", &create_compute<LAMMPS_NS::ComputeForceChains>},
    {"intruder/window", &create_compute<LAMMPS_NS::ComputeIntruderWindow>},
};

struct CommandEntry {
  const char *name;
  CommandCreatorFn run;
};

const CommandEntry kCommands[] = {
    {"error", &run_command<LAMMPS_NS::CommandError>},
};

// stock commands replaced by a guarded version of the same syntax (restart_guard.h)
const CommandEntry kReplacedCommands[] = {
    {"read_restart", &run_command<LAMMPS_NS::CommandReadRestart>},
    {"write_restart", &run_command<LAMMPS_NS::CommandWriteRestart>},
};

template <typename Map, typename Fn>
void insert_style(LAMMPS *lmp, Map &map, const char *kind, const char *name, Fn fn) {
  if (map.count(name) != 0) {
    const std::string msg = std::string("liggghts-intruder: a ") + kind + " style named '" +
                            name + "' already exists in this LIGGGHTS build";
    lmp->error->all(FLERR, msg.c_str());
  }
  map[name] = fn;
}

}  // namespace

namespace intruder {

void register_styles(LAMMPS *lmp) {
  FixMap &fixes = *(lmp->modify->*member_pointer(FixMapTag{}));
  for (const FixEntry &e : kFixes) insert_style(lmp, fixes, "fix", e.name, e.create);
  ComputeMap &computes = *(lmp->modify->*member_pointer(ComputeMapTag{}));
  for (const ComputeEntry &e : kComputes) insert_style(lmp, computes, "compute", e.name, e.create);
  CommandMap &commands = *(lmp->input->*member_pointer(CommandMapTag{}));
  for (const CommandEntry &e : kCommands) insert_style(lmp, commands, "command", e.name, e.run);
  for (const CommandEntry &e : kReplacedCommands) {
    if (commands.count(e.name) == 0) {
      const std::string msg = std::string("liggghts-intruder: this LIGGGHTS build has no command '") +
                              e.name + "' to replace";
      lmp->error->all(FLERR, msg.c_str());
    }
    commands[e.name] = e.run;
  }
  install_restart_guard(lmp);
}

const char *version() { return INTRUDER_VERSION; }

namespace {
// LIGGGHTS' layout of `-h` (LAMMPS::print_style): five names a line, 32 columns each.
template <typename Entries, typename Keep>
void print_list(std::FILE *out, const char *title, const Entries &entries, Keep keep) {
  std::fprintf(out, "\n* %s:\n\n", title);
  int pos = 0;
  for (const auto &e : entries) {
    if (!keep(e)) continue;
    std::fprintf(out, "%-32s", e.name);
    if (++pos % 5 == 0) std::fprintf(out, "\n");
  }
  if (pos % 5 != 0) std::fprintf(out, "\n");
}
}  // namespace

void print_styles(std::FILE *out) {
  std::fprintf(out, "\nStyles of liggghts-intruder %s (registered at start-up, next to the stock "
                    "styles above; doc pages in share/doc/liggghts-intruder):\n", version());
  const auto all = [](const auto &) { return true; };
  print_list(out, "Fix styles", kFixes, [](const FixEntry &e) { return !e.internal; });
  print_list(out, "Fix styles made internally by the computes (not for input scripts)", kFixes,
             [](const FixEntry &e) { return e.internal; });
  print_list(out, "Compute styles", kComputes, all);
  print_list(out, "Command styles", kCommands, all);
  print_list(out, "Stock commands replaced by guarded ones of the same syntax (restart_guard.h)",
             kReplacedCommands, all);
  std::fprintf(out, "\n");
}

}  // namespace intruder

extern "C" const char *intruder_version() { return intruder::version(); }

extern "C" void intruder_register_styles(void *lmp) {
  intruder::register_styles(static_cast<LAMMPS *>(lmp));
}
