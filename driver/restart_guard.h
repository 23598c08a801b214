/* ----------------------------------------------------------------------
   read_restart and write_restart, guarded. They replace the stock commands
   (same syntax; style_registry.cpp registers them over the stock ones) and
   add what a batch run on a shared file system needs:

   write_restart FILE ...  writes FILE.part, reads it back on rank 0 (a
       LIGGGHTS instance of its own on MPI_COMM_SELF) and renames it to FILE
       only when it holds every atom whole: a file system that fills up or
       fails during the write stops the run with a message naming FILE,
       instead of a restart file cut short that reads as a packing of
       fewer atoms, or as zeros. FILE is never half-written.
   read_restart FILE ...   reads FILE on rank 0 alone first, then on every
       rank. LIGGGHTS 3.8 reads a file cut short on one rank into an error,
       but on several ranks into an endless loop (a rank skips a zero-length
       record of the atoms outside its sub-domain for ever); the first read
       turns any damage into an error on every rank.
   Both check every atom of the file: a finite position, velocity and
   angular velocity, a radius and a mass > 0.

   A file name with '*' or '%' (a restart per timestep or per processor)
   is passed to the stock command unguarded.

   The LIGGGHTS version string. Debian's libliggghts prints, after 1 in 5
   ERROR lines, a "tip of the day" from a std::string that is destroyed
   before it is printed (error_special.h, SpecialMessages::generate_message):
   random bytes in the screen and the log. It does so only when the version
   string holds "PUBLIC"; install_restart_guard() spells it "Public" in
   universe->version (its own copy, allocated by Universe). Restart files store and compare that
   string, so the two commands run the stock ones with the original string:
   a restart file written here is byte for byte the one stock LIGGGHTS
   writes, and reads without a version warning either way.
------------------------------------------------------------------------- */

#ifdef COMMAND_CLASS

CommandStyle(read_restart,CommandReadRestart)
CommandStyle(write_restart,CommandWriteRestart)

#else

#ifndef INTRUDER_RESTART_GUARD_H
#define INTRUDER_RESTART_GUARD_H

#include "pointers.h"

namespace intruder {

// The version string swap (see above) for `lmp`; called by register_styles.
void install_restart_guard(LAMMPS_NS::LAMMPS *lmp);

// For the executable's MPI_Abort and MPI_Finalize (driver/main.cpp): true while
// rank 0 reads a restart file back; the reading's own errors end there.
bool restart_check_running();
// Prints the failed check (what was read, why, LIGGGHTS' ERROR line of the
// reading) to the screen and the log of the run.
void report_restart_check();
// The executable calls it: a failed check then aborts every rank with that
// message (MPI_Finalize / MPI_Abort of the executable). A program that links
// the styles without those gets the reading's messages on its screen instead.
void restart_check_aborts(bool on);

}  // namespace intruder


namespace LAMMPS_NS {

class CommandReadRestart : protected Pointers {
 public:
  explicit CommandReadRestart(class LAMMPS *lmp) : Pointers(lmp) {}
  void command(int, char **);
};

class CommandWriteRestart : protected Pointers {
 public:
  explicit CommandWriteRestart(class LAMMPS *lmp) : Pointers(lmp) {}
  void command(int, char **);
};

}  // namespace LAMMPS_NS

#endif
#endif
