// A LIGGGHTS instance for in-process tests: created through the library
// constructor with this package's styles registered, screen and log written
// to files named after the test (LIGGGHTS exits the process on an error; read
// the .log to see why).
#ifndef INTRUDER_TEST_LIGGGHTS_SESSION_H
#define INTRUDER_TEST_LIGGGHTS_SESSION_H

#include <string>
#include <vector>

namespace LAMMPS_NS {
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

// Whitespace-separated numeric table, '#' comments skipped.
std::vector<std::vector<double>> read_table(const std::string &path);

// Mass of a sphere of diameter d and density rho.
double sphere_mass(double d, double rho);

}  // namespace intruder_test

#endif
