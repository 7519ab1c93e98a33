// Accelerated projected gradient (APGD: Nesterov's method with an adaptive step and gradient
// restart, Mazhar, Heyn, Negrut, Tasora 2015, ACM TOG 34(3) 32) for one step's contact
// problem, beside NLGS: the same laws, the same residual, the same stopping rule.
//
// The problem NLGS solves (Signorini with adhesion, Coulomb and rolling friction, docs/model.md)
// is, per contact with r' = (N + Na, T, S), r' in the cone K = {N' >= 0, |T| <= mu N',
// |S| <= mu_r l N'} and the De Saxce velocity u^ = (u_n + mu |u_t| + mu_r l |w|, u_t, w) in the
// dual cone K*, with r'.u^ = 0 (u = W r + b). For a fixed shift mu |u_t| + mu_r l |w| it is
// the optimality condition of the convex QP min 1/2 r'^T W r' + (b + shift)^T r' over K, which
// APGD solves; the shift is taken from the current iterate (every `shift_every` iterations),
// so that a fixed point is a solution of the frictional problem, not of its convex relaxation.
// The gradient W r + b + shift is computed through the bodies, v = v_free + M^-1 H^T r and
// u = H v + shift (matrix-free, as the sweep), from scratch at every iteration (no drift);
// the step is scaled per row by 1 / W_aa (the diagonal of the local blocks) and the
// projection onto K is exact in that metric. Convergence is Nlgs::residual (the contact-law
// residual, the same number NLGS stops on), with NLGS's absolute floor.
//
// Supported: every law whose admissible set is that cone, i.e. all of talus's but the impact
// switch of restitution_n > 0 (contacts::ContactSolve::open_shift), which is not convex; bond
// rupture is tested after the step, as with NLGS. Serial only (no Coupling).
#pragma once

#include <cstdint>
#include <vector>

#include "talus/contacts/contact_list.hpp"
#include "talus/core/types.hpp"
#include "talus/solver/nlgs.hpp"

namespace talus::solver {

struct ApgdSettings {
  Real tolerance = 1e-4;       ///< on the contact-law residual (Nlgs::residual)
  int max_iterations = 10000;  ///< cap per solve (a warning and a non-converged step)
  int min_iterations = 1;
  int check_every = 1;  ///< residual checked every k iterations (each check costs a pass)
  /// Iterations between updates of the De Saxce shift: 1 takes it at the extrapolated point
  /// of every iteration (no extra pass); k > 1 freezes it for k iterations (a convex QP each)
  /// and restarts the momentum when it changes.
  int shift_every = 1;
  bool restart = true;  ///< gradient restart (O'Donoghue & Candes), as in Mazhar et al.
};

/// APGD's settings from a step's solve settings: tolerance, caps and check_every as given.
inline ApgdSettings apgd_settings(const NlgsSettings& s) {
  ApgdSettings a;
  a.tolerance = s.tolerance;
  a.max_iterations = s.max_sweeps;
  a.min_iterations = s.min_sweeps;
  a.check_every = s.check_every;
  return a;
}

class Apgd {
 public:
  Apgd(ApgdSettings settings, KernelFeatures features);
  const ApgdSettings& settings() const { return settings_; }
  void set_features(const KernelFeatures& features) { features_ = features; }
  /// A new stopping tolerance from the next solve on (> 0).
  void set_tolerance(Real tolerance);

  /// Solves the contact problem in place, as Nlgs::solve: impulses in `contacts` (the warm
  /// start on entry), `bodies` holding v_free + M^-1 H^T r on entry and on return. A step that
  /// reaches the cap is counted in `counters` (the run's, shared with NLGS) and warned about
  /// as NLGS does. SolveReport::sweeps holds the iterations. Serial: throws RuntimeError for a
  /// contact with an impact switch (restitution_n > 0).
  SolveReport solve(contacts::ContactList& list, SolverBodies& bodies, std::int64_t step,
                    StepCounters& counters);

  /// The iteration itself, for solve() and the work-precision traces. start(): x from the
  /// impulses in `contacts`, v_free from `free_bodies`; sets `bodies` = v_free + M^-1 H^T x.
  void start(std::vector<contacts::ContactSolve>& contacts, const SolverBodies& free_bodies,
             SolverBodies& bodies);
  /// One iteration: the impulses in `contacts` and the velocities in `bodies` are the new
  /// iterate x_{k+1} (always consistent: bodies = v_free + M^-1 H^T x).
  void iterate(std::vector<contacts::ContactSolve>& contacts, SolverBodies& bodies);

  Real lipschitz() const { return lipschitz_; }            ///< current estimate (scaled metric)
  std::int64_t restarts() const { return restarts_; }      ///< over this object's life
  std::int64_t backtracks() const { return backtracks_; }  ///< step halvings, idem

 private:
  void scatter(const std::vector<contacts::ContactSolve>& contacts, const std::vector<Real>& x,
               std::vector<Vec2>& v, std::vector<Real>& w) const;
  void update_shift(const std::vector<contacts::ContactSolve>& contacts, const SolverBodies& b);

  ApgdSettings settings_;
  KernelFeatures features_;
  Real lipschitz_ = 1;  // kept from one solve to the next (the next step's first guess)
  Real theta_ = 1, beta_ = 0;
  int since_shift_ = 0;
  std::int64_t restarts_ = 0, backtracks_ = 0;
  // Per contact (3 per contact: n, t, s): the previous iterate, the trial; the frozen shift.
  std::vector<Real> x_old_, x_trial_, shift_;
  // Per body: free velocities, previous iterate's, the extrapolated point's, the trial's.
  std::vector<Vec2> v_free_, v_old_, v_y_, v_trial_;
  std::vector<Real> w_free_, w_old_, w_y_, w_trial_;
  std::vector<Vec2> inv_mass_, mass_;  // per axis; the mass 0 where the inverse mass is 0
  std::vector<Real> inv_inertia_, inertia_;
  std::vector<Real> speed_;  // solve(): scratch for the round-off floor
};

}  // namespace talus::solver
