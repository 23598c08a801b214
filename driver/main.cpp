/* ----------------------------------------------------------------------
   liggghts-intruder: the stock LIGGGHTS main program (src/main.cpp of
   LIGGGHTS 3.8) with this package's styles registered before the input is
   read. Same command line as `liggghts`: -in, -var, -log, -echo, -screen,
   -partition, ...; runs under mpirun like it. Two additions:
     -h / -help      LIGGGHTS' help and style lists, then this package's styles
                     (LIGGGHTS prints its lists and exits inside its constructor,
                     so ours are printed by an exit handler, after them);
     --version / -version   the package's version, exit status 0.

   Nothing of an error is lost in a batch run. LIGGGHTS 3.8's Error::one
   prints "ERROR on proc N: ..." to the screen and calls MPI_Abort at once;
   Error::all closes the log and calls MPI_Abort with several partitions.
   With stdout or the log redirected to a file (SLURM, the study runner,
   `> file`) they are fully buffered, and the abort kills the process with
   the message still in the buffer. So:
     - stdout is made line-buffered before LIGGGHTS starts (the screen is
       stdout unless -screen FILE is given);
     - this executable defines MPI_Abort (the MPI profiling interface: every
       MPI function is also available as PMPI_...): it flushes every open
       stream (the screen, a -screen FILE, the log, print/fix print files)
       and then calls PMPI_Abort. libliggghts.so refers to MPI_Abort as an
       undefined symbol, so the linker exports this definition from the
       executable and the library's calls bind to it (checked by
       tests/python/test_hostile.py and `nm -D liggghts-intruder`).
   read_restart and write_restart first read the file back on rank 0 in a
   LIGGGHTS of their own (driver/restart_guard.h); an error of that reading
   is LIGGGHTS' Error::all (MPI_Finalize, then exit) or Error::one
   (MPI_Abort) on rank 0 alone. MPI_Finalize is defined here too: during
   that reading it prints what failed and aborts every rank (a finalize on
   one rank would wait for the others for ever); otherwise it is
   PMPI_Finalize.
------------------------------------------------------------------------- */

#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "input.h"
#include "lammps.h"
#include "restart_guard.h"
#include "style_registry.h"

using namespace LAMMPS_NS;

extern "C" int MPI_Abort(MPI_Comm comm, int errorcode) {
  if (intruder::restart_check_running()) {
    intruder::report_restart_check();
    comm = MPI_COMM_WORLD;  // the reading's communicator is MPI_COMM_SELF: end every rank
  }
  std::fflush(nullptr);  // every open output stream: screen, log, files written by the deck
  return PMPI_Abort(comm, errorcode);
}

extern "C" int MPI_Finalize() {
  if (intruder::restart_check_running()) {
    intruder::report_restart_check();
    std::fflush(nullptr);
    return PMPI_Abort(MPI_COMM_WORLD, 1);
  }
  return PMPI_Finalize();
}

namespace {
void print_package_styles() { intruder::print_styles(stdout); }

bool has_arg(int argc, char **argv, const char *a, const char *b) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], a) == 0 || std::strcmp(argv[i], b) == 0) return true;
  return false;
}
}  // namespace

int main(int argc, char **argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  if (has_arg(argc, argv, "--version", "-version")) {
    std::printf("liggghts-intruder %s (LIGGGHTS 3.8 with this package's styles)\n",
                intruder::version());
    return 0;
  }
  MPI_Init(&argc, &argv);
  intruder::restart_check_aborts(true);

  if (has_arg(argc, argv, "-h", "-help")) {
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank == 0) std::atexit(print_package_styles);
  }

  LAMMPS *lammps = new LAMMPS(argc, argv, MPI_COMM_WORLD);
  intruder::register_styles(lammps);
  lammps->input->file();
  delete lammps;

  MPI_Finalize();
  return 0;
}
