#include "command_error.h"

#include <unistd.h>

#include <sys/stat.h>

#include <cstring>
#include <sstream>
#include <string>

#include "error.h"
#include "input.h"
#include "memory.h"

using namespace LAMMPS_NS;

namespace {

bool is_readable_file(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 && S_ISREG(st.st_mode) && access(path, R_OK) == 0;
}

bool is_writable_dir(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 && S_ISDIR(st.st_mode) && access(path, W_OK | X_OK) == 0;
}

// is `value` one of the blank-separated words of `words`?
bool is_one_of(const char *value, const char *words) {
  std::istringstream in(words);
  std::string w;
  while (in >> w)
    if (w == value) return true;
  return false;
}

}  // namespace

void CommandError::command(int narg, char **arg) {
  // error unless_file PATH text ... / unless_dir PATH text ... / unless_in VALUE WORDS text ...
  int first = 0;
  if (narg >= 1 && (strcmp(arg[0], "unless_file") == 0 || strcmp(arg[0], "unless_dir") == 0)) {
    if (narg < 3)
      error->all(FLERR, "error: usage: error unless_file|unless_dir PATH \"message\"");
    // every rank sees the same file system here; rank 0 decides for all
    int ok = 0;
    if (comm_me() == 0)
      ok = strcmp(arg[0], "unless_file") == 0 ? is_readable_file(arg[1]) : is_writable_dir(arg[1]);
    MPI_Bcast(&ok, 1, MPI_INT, 0, world);
    if (ok) return;
    first = 2;
  } else if (narg >= 1 && strcmp(arg[0], "unless_in") == 0) {
    if (narg < 4)
      error->all(FLERR, "error: usage: error unless_in VALUE \"WORD ...\" \"message\"");
    if (is_one_of(arg[1], arg[2])) return;  // the same words on every rank: no broadcast
    first = 3;
  }

  std::string message;
  for (int i = first; i < narg; i++) message += (i > first ? " " : "") + std::string(arg[i]);
  if (message.empty()) message = "error command without a message";

  // variables in a quoted message are substituted here, as print does
  int maxstr = static_cast<int>(message.size()) + 1, maxwork = maxstr;
  char *str = static_cast<char *>(memory->smalloc(maxstr, "error:str"));
  char *work = static_cast<char *>(memory->smalloc(maxwork, "error:work"));
  strcpy(str, message.c_str());
  input->substitute(str, work, maxstr, maxwork, 0);
  message = str;
  memory->sfree(str);
  memory->sfree(work);
  error->all(FLERR, message.c_str());
}

int CommandError::comm_me() const {
  int me = 0;
  MPI_Comm_rank(world, &me);
  return me;
}
