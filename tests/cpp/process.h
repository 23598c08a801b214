// Running liggghts-intruder / liggghts as separate processes: LIGGGHTS exits
// the process on an error, so error paths and MPI runs are tested this way.
#ifndef INTRUDER_TEST_PROCESS_H
#define INTRUDER_TEST_PROCESS_H

#include <string>
#include <vector>

namespace intruder_test {

struct ProcessResult {
  int exit_code;
  std::string output;  // stdout and stderr together
};

// Runs a shell command line and collects its output and exit code.
ProcessResult run_command(const std::string &command_line);

// Writes lines to a file, one a line.
void write_lines(const std::string &path, const std::vector<std::string> &lines);

// mpirun (from CMake's FindMPI) with the flags this machine needs: running
// as root in a container, and 2 ranks on 2 cores.
std::string mpirun(int ranks);

}  // namespace intruder_test

#endif
