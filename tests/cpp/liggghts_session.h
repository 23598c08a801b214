// A LIGGGHTS instance for in-process tests: created through the library
// constructor with this package's styles registered, screen and log written
// to files named after the test (LIGGGHTS exits the process on an error; read
// the .log to see why).
#ifndef INTRUDER_TEST_LIGGGHTS_SESSION_H
#define INTRUDER_TEST_LIGGGHTS_SESSION_H

#include <string>
#include <vector>

namespace LAMMPS_NS {
class Compute;
class LAMMPS;
class FixVirtualSpring;
}  // namespace LAMMPS_NS

namespace intruder_test {

class Session {
 public:
  explicit Session(const std::string &name);
  ~Session();
  Session(const Session &) = delete;
  Session &operator=(const Session &) = delete;

  void cmd(const std::string &line);
  void cmds(const std::vector<std::string> &lines);
  double equal(const std::string &variable_name);  // an equal-style variable's value
  LAMMPS_NS::FixVirtualSpring *spring(const std::string &fix_id);
  LAMMPS_NS::Compute *compute(const std::string &compute_id);
  // a compute's global vector, evaluated now
  std::vector<double> compute_vector(const std::string &compute_id);
  LAMMPS_NS::LAMMPS *lmp() { return lmp_; }
  double kinetic_energy();  // translational + rotational, all local atoms (1 rank)

 private:
  LAMMPS_NS::LAMMPS *lmp_;
};

// The material and contact model block shared by the tests (Table 1 of the
// paper: Hertz with tangential history, E = 1e8 Pa, nu = 0.3, e = 0.5).
// `friction` is the grain-grain and grain-wall sliding coefficient.
std::vector<std::string> granular_preamble(const std::string &boundary, double xlo, double xhi,
                                           double ylo, double yhi, double zlo, double zhi,
                                           double friction);

// A small settled bed, 0.06 x 0.06 m periodic in x and y on a base plane,
// ~160 grains of 10 mm with the intruder (atom 1) near the bottom at
// x = 0.015 m; settled 0.24 s at dt = 2e-5 s and written to `restart`.
void settle_small_bed(const std::string &restart);

// Commands that make the small bed's restart file runnable again: read it,
// then re-issue the settings a restart file does not hold. `store_wall_force`
// adds store_force yes to the base (compute intruder/work needs it).
std::vector<std::string> read_small_bed(const std::string &restart, double dt,
                                        bool store_wall_force);
std::vector<std::string> small_bed_settings(double dt, bool store_wall_force);

// Whitespace-separated numeric table, '#' comments skipped.
std::vector<std::vector<double>> read_table(const std::string &path);

// Mass of a sphere of diameter d and density rho.
double sphere_mass(double d, double rho);

}  // namespace intruder_test

#endif
