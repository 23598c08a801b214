#include "work_budget.h"

#include <cmath>

namespace intruder {

double effective_young(double e_i, double nu_i, double e_j, double nu_j) {
  return 1.0 / ((1.0 - nu_i * nu_i) / e_i + (1.0 - nu_j * nu_j) / e_j);
}

double effective_shear(double e_i, double nu_i, double e_j, double nu_j) {
  return 1.0 / (2.0 * (2.0 - nu_i) * (1.0 + nu_i) / e_i + 2.0 * (2.0 - nu_j) * (1.0 + nu_j) / e_j);
}

double hertz_normal_force(double y_eff, double r_eff, double overlap) {
  if (overlap <= 0.0) return 0.0;
  return 4.0 / 3.0 * y_eff * std::sqrt(r_eff * overlap) * overlap;
}

double hertz_normal_energy(double y_eff, double r_eff, double overlap) {
  if (overlap <= 0.0) return 0.0;
  return 8.0 / 15.0 * y_eff * std::sqrt(r_eff * overlap) * overlap * overlap;
}

double hertz_tangential_energy(double g_eff, double r_eff, double overlap, double shear_sq) {
  if (overlap <= 0.0) return 0.0;
  return 0.5 * 8.0 * g_eff * std::sqrt(r_eff * overlap) * shear_sq;
}

}  // namespace intruder
