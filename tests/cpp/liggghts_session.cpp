#include "liggghts_session.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "atom.h"
#include "compute.h"
#include "fix_virtual_spring.h"
#include "input.h"
#include "lammps.h"
#include "modify.h"
#include "style_registry.h"
#include "variable.h"

namespace intruder_test {

Session::Session(const std::string &name) {
  const std::string log = name + ".log";
  const std::string screen = name + ".screen";
  std::vector<std::string> args = {"liggghts", "-log", log, "-screen", screen, "-echo", "log"};
  std::vector<char *> argv;
  for (auto &a : args) argv.push_back(&a[0]);
  lmp_ = new LAMMPS_NS::LAMMPS(static_cast<int>(argv.size()), argv.data(), MPI_COMM_WORLD);
  intruder::register_styles(lmp_);
}

Session::~Session() { delete lmp_; }

void Session::cmd(const std::string &line) { lmp_->input->one(line.c_str()); }

void Session::cmds(const std::vector<std::string> &lines) {
  for (const auto &l : lines) cmd(l);
}

double Session::equal(const std::string &variable_name) {
  std::string n = variable_name;
  const int index = lmp_->input->variable->find(&n[0]);
  if (index < 0) throw std::runtime_error("no variable " + variable_name);
  return lmp_->input->variable->compute_equal(index);
}

LAMMPS_NS::FixVirtualSpring *Session::spring(const std::string &fix_id) {
  LAMMPS_NS::Fix *f = lmp_->modify->find_fix_id(fix_id.c_str());
  auto *s = dynamic_cast<LAMMPS_NS::FixVirtualSpring *>(f);
  if (!s) throw std::runtime_error("no fix virtual/spring with ID " + fix_id);
  return s;
}

LAMMPS_NS::Compute *Session::compute(const std::string &compute_id) {
  const int index = lmp_->modify->find_compute(compute_id.c_str());
  if (index < 0) throw std::runtime_error("no compute with ID " + compute_id);
  return lmp_->modify->compute[index];
}

std::vector<double> Session::compute_vector(const std::string &compute_id) {
  LAMMPS_NS::Compute *c = compute(compute_id);
  c->compute_vector();
  return std::vector<double>(c->vector, c->vector + c->size_vector);
}

double Session::kinetic_energy() {
  LAMMPS_NS::Atom *a = lmp_->atom;
  double ke = 0.0;
  for (int i = 0; i < a->nlocal; i++) {
    const double m = a->rmass[i];
    const double *v = a->v[i];
    const double *w = a->omega[i];
    const double inertia = 0.4 * m * a->radius[i] * a->radius[i];
    ke += 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    ke += 0.5 * inertia * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  }
  return ke;
}

std::vector<std::string> granular_preamble(const std::string &boundary, double xlo, double xhi,
                                           double ylo, double yhi, double zlo, double zhi,
                                           double friction) {
  std::ostringstream box;
  box.precision(17);
  box << "region box block " << xlo << " " << xhi << " " << ylo << " " << yhi << " " << zlo
      << " " << zhi << " units box";
  std::ostringstream mu;
  mu.precision(17);
  mu << "fix m4 all property/global coefficientFriction peratomtypepair 1 " << friction;
  return {"atom_style granular",
          "atom_modify map array",
          "boundary " + boundary,
          "newton off",
          "communicate single vel yes",
          "units si",
          box.str(),
          "create_box 1 box",
          "neighbor 0.002 bin",
          "neigh_modify delay 0",
          "fix m1 all property/global youngsModulus peratomtype 1e8",
          "fix m2 all property/global poissonsRatio peratomtype 0.3",
          "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
          mu.str(),
          "pair_style gran model hertz tangential history",
          "pair_coeff * *"};
}

void settle_small_bed(const std::string &restart) {
  Session s("small_bed_settle");
  s.cmds(granular_preamble("p p f", 0, 0.06, 0, 0.06, 0, 0.12, 0.36));
  s.cmds({"timestep 2e-5", "create_atoms 1 single 0.015 0.03 0.0051",
          "set atom 1 diameter 0.01 density 2650", "group intr id 1",
          "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0",
          "fix grav all gravity 9.81 vector 0 0 -1", "fix integr all nve/sphere",
          "region bed block 0 0.06 0 0.06 0 0.12 units box",
          "fix pts all particletemplate/sphere 15485863 atom_type 1 density constant 2650 "
          "radius constant 0.005",
          "fix pdd all particledistribution/discrete 15485867 1 pts 1.0",
          "fix ins all insert/pack seed 32452843 distributiontemplate pdd insert_every once "
          "overlapcheck yes all_in yes particles_in_region 160 region bed",
          "run 1", "unfix ins", "run 12000", "write_restart " + restart});
}

std::vector<std::string> small_bed_settings(double dt, bool store_wall_force) {
  std::ostringstream step;
  step.precision(17);
  step << "timestep " << dt;
  return {"neighbor 0.002 bin", "neigh_modify delay 0",
          "fix m1 all property/global youngsModulus peratomtype 1e8",
          "fix m2 all property/global poissonsRatio peratomtype 0.3",
          "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
          "fix m4 all property/global coefficientFriction peratomtypepair 1 0.36",
          "pair_style gran model hertz tangential history", "pair_coeff * *", step.str(),
          std::string("fix floor all wall/gran model hertz tangential history primitive type 1 "
                      "zplane 0.0") + (store_wall_force ? " store_force yes" : ""),
          "fix grav all gravity 9.81 vector 0 0 -1", "fix integr all nve/sphere"};
}

std::vector<std::string> read_small_bed(const std::string &restart, double dt,
                                        bool store_wall_force) {
  std::vector<std::string> c = {"atom_style granular", "atom_modify map array",
                                "read_restart " + restart, "newton off",
                                "communicate single vel yes"};
  const auto s = small_bed_settings(dt, store_wall_force);
  c.insert(c.end(), s.begin(), s.end());
  return c;
}

std::vector<std::vector<double>> read_table(const std::string &path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::vector<double> row;
    double v;
    while (ss >> v) row.push_back(v);
    if (!row.empty()) rows.push_back(row);
  }
  return rows;
}

double sphere_mass(double d, double rho) { return rho * M_PI * d * d * d / 6.0; }

}  // namespace intruder_test
