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
     error unless_ends PATH "LINE" "text ..."
                                         stop unless the last line of PATH (ended by its
                                         newline) is LINE: a file written whole
     error unless_word "${NAME}" "text ..."
                                         stop if the value (substituted here) holds a blank
     error unless_numbers WHERE RULE ... stop at the first variable that breaks its rule:
                                         RULE = [LO<|LO<=]NAME[:int][>X|>=X|<X|<=X|=A|B...],
                                         the message "WHERE NAME = 'value' must be ..."

   The checks let a deck test its input paths first and name them, instead
   of LIGGGHTS' own "Cannot open ..." later (Error::one, on one rank), and
   test a word-valued variable (LIGGGHTS 3.8's `if` compares numbers only).
   unless_numbers checks a value is a number before any `if` evaluates it
   (LIGGGHTS' own parser calls "nan" or "0x10" an "Invalid Boolean syntax")
   and that it lies in the range physics allows, naming the variable;
   the decks' rules are also read by intruder-diagnose to check --set.
------------------------------------------------------------------------- */

#ifdef COMMAND_CLASS

CommandStyle(error,CommandError)

#else

#ifndef LMP_COMMAND_ERROR_H
#define LMP_COMMAND_ERROR_H

#include <string>

#include "pointers.h"

namespace LAMMPS_NS {

class CommandError : protected Pointers {
 public:
  explicit CommandError(class LAMMPS *lmp) : Pointers(lmp) {}
  void command(int, char **);

 private:
  int comm_me() const;
  std::string substituted(const char *text);
  void check_numbers(int narg, char **arg);
};

}  // namespace LAMMPS_NS

#endif
#endif
