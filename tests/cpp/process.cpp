#include "process.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

extern char **environ;

namespace intruder_test {

ProcessResult run_command(const std::string &command_line) {
  const std::string cmd = command_line + " 2>&1";
  FILE *pipe = popen(cmd.c_str(), "r");
  if (!pipe) throw std::runtime_error("cannot start: " + command_line);
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  const int status = pclose(pipe);
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return {code, out};
}

void write_lines(const std::string &path, const std::vector<std::string> &lines) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  for (const auto &l : lines) f << l << "\n";
}

std::string mpirun(int ranks) {
  // A test process that initialised MPI itself (a singleton) carries OpenMPI
  // and PMIx variables in its environment; an mpirun started with them exits
  // at once. Start it without them.
  std::string unset;
  for (char **e = environ; *e; ++e) {
    const std::string var(*e);
    const std::string name = var.substr(0, var.find('='));
    for (const char *prefix : {"OMPI_", "PMIX_", "ORTE_", "OPAL_"})
      if (name.rfind(prefix, 0) == 0) unset += " -u " + name;
  }
  // OpenMPI refuses root unless told; CI and these machines run as root.
  return "env" + unset + " OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " +
         std::string(INTRUDER_MPIEXEC) + " --oversubscribe -np " + std::to_string(ranks) + " ";
}

}  // namespace intruder_test
