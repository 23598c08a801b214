// A program of someone else's that links this package's styles into LIGGGHTS through the
// installed package (find_package(liggghts-intruder) or pkg-config liggghts-intruder):
//   consumer DECK [LIGGGHTS arguments...]
// opens LIGGGHTS through its C library interface, registers the styles, reads DECK.
// tests/python/test_install.py builds it both ways against an installed copy and checks
// that it gives the same output as the installed liggghts-intruder.
#include <mpi.h>

#include <cstdio>
#include <vector>

#include "library.h"
#include "style_registry.h"

int main(int argc, char **argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: consumer DECK [LIGGGHTS arguments...]\n");
    return 2;
  }
  MPI_Init(&argc, &argv);
  std::vector<char *> args{argv[0]};
  for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
  void *lmp = nullptr;
  lammps_open(static_cast<int>(args.size()), args.data(), MPI_COMM_WORLD, &lmp);
  intruder_register_styles(lmp);
  std::printf("consumer: liggghts-intruder %s styles registered\n", intruder_version());
  lammps_file(lmp, argv[1]);
  lammps_close(lmp);
  MPI_Finalize();
  return 0;
}
