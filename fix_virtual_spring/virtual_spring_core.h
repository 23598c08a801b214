// The virtual spring of Eq. 3 and its work integrals, free of LIGGGHTS types.
//
//   T = K (x_tether - x_intruder)                    (Eq. 3, along one axis)
//   T = max(T, 0)                                     with a cable (cannot push)
//   W_spring = \int T dx_intruder   work of the spring on the intruder
//   W_puller = \int T dx_tether     work of the puller on the spring
//   E_el     = 1/2 K e^2            (e = max(e, 0) with a cable)
//
// Integration: the tether is advanced by V dt each step, then the trapezoid
// rule over the step,  dW = 1/2 (T_old + T_new) dx,  is applied to both
// integrals.  With a linear spring this makes W_puller - W_spring = E_el
// an algebraic identity (exact to round-off, whatever the integrator), because
//   1/2 (T_old + T_new)(de) = 1/2 K (e_old + e_new)(e_new - e_old) = dE_el.
// Against velocity-Verlet, W_spring equals the intruder's kinetic energy to
// O((omega dt)^2) (a bounded, non-growing shadow-energy error).
#ifndef INTRUDER_VIRTUAL_SPRING_CORE_H
#define INTRUDER_VIRTUAL_SPRING_CORE_H

namespace intruder {

struct SpringParams {
  double k = 0.0;         // spring constant K [N/m], > 0
  double velocity = 0.0;  // tether velocity V [m/s]
  bool cable = false;     // tension-only (a wire cannot push)
  double ramp = 0.0;      // the tether accelerates uniformly to V over this time [s] (0: at once)
};

struct SpringState {
  double tether = 0.0;    // tether position along the axis [m]
  double elapsed = 0.0;   // time the tether has moved [s]
  double x_prev = 0.0;    // intruder position at the last force evaluation [m]
  double t_prev = 0.0;    // tension at the last force evaluation [N]
  double w_spring = 0.0;  // \int T dx_intruder [J]
  double w_puller = 0.0;  // \int T dx_tether [J]
};

// Distance the tether has moved after time t of its motion: V t without a
// ramp; V t^2 / (2 t_r) for t < t_r and V (t - t_r / 2) after with one.
double tether_travel(const SpringParams &p, double t);

// Tension for a given extension e = x_tether - x_intruder.
double spring_tension(const SpringParams &p, double extension);

// Elastic energy 1/2 K e^2 stored at extension e (0 for a slack cable).
double spring_energy(const SpringParams &p, double extension);

// Set the reference point of the integrals at the current intruder position
// without accumulating work (start of a run, after a restart). Returns T.
double spring_prime(const SpringParams &p, SpringState &s, double x_intruder);

// Advance one step of length dt: move the tether, evaluate T at the new
// intruder position and accumulate both work integrals. Returns T.
double spring_advance(const SpringParams &p, SpringState &s, double dt, double x_intruder);

}  // namespace intruder

#endif
