#include "process.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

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
  // OpenMPI refuses root unless told; CI and these machines run as root.
  setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  return std::string(INTRUDER_MPIEXEC) + " --oversubscribe -np " + std::to_string(ranks) + " ";
}

}  // namespace intruder_test
