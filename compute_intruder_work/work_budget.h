// Work split of Eq. 7 and the energy audit, free of LIGGGHTS types.
//
// Contact energies follow LIGGGHTS 3.8's `model hertz tangential history`
// (normal_model_hertz.h, tangential_model_history.h):
//   F_n,el = k_n delta,   k_n = 4/3 Y* sqrt(R* delta)
//     => E_n = int F dd = 8/15 Y* sqrt(R*) delta^(5/2)
//   F_t,el = -k_t s,      k_t = 8 G* sqrt(R* delta)
//     => E_t = 1/2 k_t |s|^2   (s: the stored shear displacement)
//   Y* = 1 / ((1-nu_i^2)/E_i + (1-nu_j^2)/E_j)
//   G* = 1 / (2(2-nu_i)(1+nu_i)/E_i + 2(2-nu_j)(1+nu_j)/E_j)
//   R* = r_i r_j / (r_i + r_j)   (R* = r_i against a wall)
// E_t is the energy of the tangential spring at its current stiffness; since
// k_t changes with delta, the tangential force is not exactly conservative,
// and the audit counts that difference as dissipation.
#ifndef INTRUDER_WORK_BUDGET_H
#define INTRUDER_WORK_BUDGET_H

namespace intruder {

double effective_young(double e_i, double nu_i, double e_j, double nu_j);
double effective_shear(double e_i, double nu_i, double e_j, double nu_j);
double hertz_normal_force(double y_eff, double r_eff, double overlap);
double hertz_normal_energy(double y_eff, double r_eff, double overlap);
double hertz_tangential_energy(double g_eff, double r_eff, double overlap, double shear_sq);

// int f(t) dt by the trapezoid rule, one sample per step.
struct TimeIntegral {
  double value = 0.0;
  double last = 0.0;
  bool primed = false;
  // start (or resume after a run boundary) at f without accumulating
  void prime(double f) { last = f; primed = true; }
  void add(double f, double dt) {
    value += 0.5 * dt * (last + f);
    last = f;
  }
};

// int f dx by the trapezoid rule along a path x.
struct PathIntegral {
  double value = 0.0;
  double last_f = 0.0;
  double last_x = 0.0;
  bool primed = false;
  void prime(double f, double x) { last_f = f; last_x = x; primed = true; }
  void add(double f, double x) {
    value += 0.5 * (last_f + f) * (x - last_x);
    last_f = f;
    last_x = x;
  }
};

// Definitions of the work done on the intruder (the paper's Eq. 7 reads
// W_bulk = W_spring - W_intruder).
enum class WorkDefinition {
  // W_intruder = the energy the intruder keeps: dKE (translational and
  // rotational) + dPE (gravity). W_bulk is then the work the intruder passes
  // on through its contacts (default: the physically consistent reading).
  Energy,
  // W_intruder = int F_intr . dx along the drag axis, with F_intr the contact
  // force of the grains on the intruder (Eq. 4), as Eq. 7 is written.
  Literal
};

struct WorkSplit {
  double w_spring = 0.0;            // work of the spring on the intruder [J]
  double w_intruder_energy = 0.0;   // dKE + dPE of the intruder [J]
  double w_intruder_literal = 0.0;  // int F_intr dx [J]

  double w_intruder(WorkDefinition d) const {
    return d == WorkDefinition::Energy ? w_intruder_energy : w_intruder_literal;
  }
  double w_bulk(WorkDefinition d) const { return w_spring - w_intruder(d); }
  // W_bulk / W_spring; 0 before the spring has done any work
  double fraction(WorkDefinition d) const { return w_spring != 0.0 ? w_bulk(d) / w_spring : 0.0; }
};

// Where the puller's work went, every term measured on its own:
//   W_puller = dKE_intruder + dE_spring + dKE_bulk + dPE + dE_contact + D + residual
// with the dissipation measured from the power that flows into the contacts,
//   D = -W_contact - dE_contact,   W_contact = int sum_i (F_c,i.v_i + tau_i.w_i) dt,
// not taken as the remainder.
struct EnergyAudit {
  double w_puller = 0.0;
  double d_ke_intruder = 0.0;
  double d_e_spring = 0.0;
  double d_ke_bulk = 0.0;
  double d_pe = 0.0;
  double d_e_contact = 0.0;
  double w_contact = 0.0;

  double dissipation() const { return -w_contact - d_e_contact; }
  double residual() const {
    return w_puller -
           (d_ke_intruder + d_e_spring + d_ke_bulk + d_pe + d_e_contact + dissipation());
  }
  double relative_residual() const { return w_puller != 0.0 ? residual() / w_puller : 0.0; }
};

}  // namespace intruder

#endif
