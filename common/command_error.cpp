#include "command_error.h"

#include <string>

#include "error.h"

using namespace LAMMPS_NS;

void CommandError::command(int narg, char **arg) {
  std::string message;
  for (int i = 0; i < narg; i++) message += (i ? " " : "") + std::string(arg[i]);
  if (message.empty()) message = "error command without a message";
  error->all(FLERR, message.c_str());
}
