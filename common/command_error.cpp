#include "command_error.h"

#include <cstring>
#include <string>

#include "error.h"
#include "input.h"
#include "memory.h"

using namespace LAMMPS_NS;

void CommandError::command(int narg, char **arg) {
  std::string message;
  for (int i = 0; i < narg; i++) message += (i ? " " : "") + std::string(arg[i]);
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
