#include "virtual_spring_core.h"

namespace intruder {

double tether_travel(const SpringParams &p, double t) {
  if (p.ramp > 0.0 && t < p.ramp) return p.velocity * t * t / (2.0 * p.ramp);
  return p.velocity * (t - 0.5 * p.ramp);
}

double spring_tension(const SpringParams &p, double extension) {
  const double t = p.k * extension;
  return (p.cable && t < 0.0) ? 0.0 : t;
}

double spring_energy(const SpringParams &p, double extension) {
  if (p.cable && extension < 0.0) return 0.0;
  return 0.5 * p.k * extension * extension;
}

double spring_prime(const SpringParams &p, SpringState &s, double x_intruder) {
  s.x_prev = x_intruder;
  s.t_prev = spring_tension(p, s.tether - x_intruder);
  return s.t_prev;
}

double spring_advance(const SpringParams &p, SpringState &s, double dt, double x_intruder) {
  const double dx_tether = p.ramp > 0.0
      ? tether_travel(p, s.elapsed + dt) - tether_travel(p, s.elapsed)
      : p.velocity * dt;
  s.tether += dx_tether;
  s.elapsed += dt;
  const double t_new = spring_tension(p, s.tether - x_intruder);
  const double t_mean = 0.5 * (s.t_prev + t_new);
  s.w_spring += t_mean * (x_intruder - s.x_prev);
  s.w_puller += t_mean * dx_tether;
  s.x_prev = x_intruder;
  s.t_prev = t_new;
  return t_new;
}

}  // namespace intruder
