/* ----------------------------------------------------------------------
   liggghts-intruder: the stock LIGGGHTS main program (src/main.cpp of
   LIGGGHTS 3.8) with this package's styles registered before the input is
   read. Same command line as `liggghts`: -in, -var, -log, -echo, -screen,
   -partition, ...; runs under mpirun like it.
------------------------------------------------------------------------- */

#include <mpi.h>

#include "input.h"
#include "lammps.h"
#include "style_registry.h"

using namespace LAMMPS_NS;

int main(int argc, char **argv) {
  MPI_Init(&argc, &argv);

  LAMMPS *lammps = new LAMMPS(argc, argv, MPI_COMM_WORLD);
  intruder::register_styles(lammps);
  lammps->input->file();
  delete lammps;

  MPI_Finalize();
  return 0;
}
