// Registration of this package's styles into a running LIGGGHTS instance.
#ifndef INTRUDER_STYLE_REGISTRY_H
#define INTRUDER_STYLE_REGISTRY_H

#include <cstdio>

namespace LAMMPS_NS { class LAMMPS; }

namespace intruder {

// Adds every style of this package to lmp's fix and compute maps. Call it
// after the LAMMPS instance is constructed and before any input is read; it
// must be called again after the `clear` command (which rebuilds Modify).
// Aborts through LIGGGHTS' error handler if a name is already taken.
void register_styles(LAMMPS_NS::LAMMPS *lmp);

// The package's version (the VERSION file of its source, e.g. "0.1.0").
const char *version();

// The styles register_styles adds, in the layout of LIGGGHTS' `-h` lists
// (liggghts-intruder -h prints them after LIGGGHTS' own).
void print_styles(std::FILE *out);

}  // namespace intruder

// The same for callers of the C library interface (lammps_open()).
extern "C" void intruder_register_styles(void *lmp);
extern "C" const char *intruder_version();

#endif
