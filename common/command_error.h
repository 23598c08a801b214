/* ----------------------------------------------------------------------
   error command: stop the run with a message, through LIGGGHTS' own error
   handler (the message goes to screen and log as "ERROR: ...", the process
   exits with status 1 on every rank). LIGGGHTS 3.8's `quit` exits with the
   same status whether or not anything went wrong, so an input script has no
   other way to report a failed check.

     error "text ..."
     error unless_file PATH "text ..."   stop unless PATH is a readable file
     error unless_dir PATH "text ..."    stop unless PATH is a writable folder
     error unless_in VALUE "A B ..." "text ..."
                                         stop unless VALUE is one of the words A B ...

   The checks let a deck test its input paths first and name them, instead
   of LIGGGHTS' own "Cannot open ..." later (Error::one, on one rank), and
   test a word-valued variable (LIGGGHTS 3.8's `if` compares numbers only).
------------------------------------------------------------------------- */

#ifdef COMMAND_CLASS

CommandStyle(error,CommandError)

#else

#ifndef LMP_COMMAND_ERROR_H
#define LMP_COMMAND_ERROR_H

#include "pointers.h"

namespace LAMMPS_NS {

class CommandError : protected Pointers {
 public:
  explicit CommandError(class LAMMPS *lmp) : Pointers(lmp) {}
  void command(int, char **);

 private:
  int comm_me() const;
};

}  // namespace LAMMPS_NS

#endif
#endif
