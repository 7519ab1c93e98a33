// Nonlinear Gauss-Seidel (NLGS) over a contact list: sweeps that solve each contact's local
// problem exactly with the others frozen and update the bodies' velocities at once.
// The sweep kernel is specialised at construction to the features the scene uses (rolling
// friction, cohesion, anisotropic dynamic walls); a scene without them pays nothing for them.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "talus/contacts/contact_list.hpp"
#include "talus/core/archive.hpp"
#include "talus/core/types.hpp"
#include "talus/solver/coupling.hpp"
#include "talus/solver/methods.hpp"

namespace talus::solver {

/// Velocities and inverse masses of the bodies the solver sees: disks first, then walls.
struct SolverBodies {
  std::vector<Vec2> v;            ///< m/s
  std::vector<Real> w;            ///< rad/s
  std::vector<Vec2> inv_mass;     ///< per axis, 1/(kg/m); 0 for an imposed axis
  std::vector<Real> inv_inertia;  ///< 1/(kg m^2/m); 0 for walls
  void resize(std::size_t n) {
    v.resize(n);
    w.resize(n);
    inv_mass.resize(n);
    inv_inertia.resize(n);
  }
  std::size_t size() const { return v.size(); }
};

/// Convergence criterion used to stop the sweeps.
enum class Criterion {
  sum_n,     ///< thesis: |sum N - sum N_prev| / |sum N| over one sweep
  quad,      ///< sqrt(sum dr^T W dr / sum r^T W r) over one sweep (LMGC90 "Quad"-like)
  residual,  ///< relative contact-law residual (natural map, W-norm); 0 exactly at a solution
  lmgc90,    ///< LMGC90's "Quad" check: QuadDV, QuadDVR and |MeanDVoR| all below 1 (Lmgc90Check)
};

/// LMGC90's convergence check of an NLGS iterate (its nlgs "Quad" test, as its source defines
/// it): a separate pass that updates nothing. Per contact, r the current impulse (normal and
/// tangential), r* its exact local solution with the other contacts frozen, the velocity
/// discrepancy Dv = W (r - r*) and the mean reaction R = (r + r*)/2; over the N contacts with
/// R != 0: QuadWR = sqrt(sum (|W r|^2 + |W r*|^2)/2 / N), MeanWRR = sum (r.W r + r*.W r*)/2 / N,
///   QuadDV   = sqrt(sum |Dv|^2 / N) / (QuadWR tol),
///   QuadDVR  = sqrt(sum |Dv|^2 |R|^2 / N) / (MeanWRR tol),
///   MeanDVoR = sum R.Dv / (N MeanWRR tol),
/// (MaxmDV, MaxmDVR the same with the largest contact's term); converged when QuadDV, QuadDVR
/// and |MeanDVoR| are all below 1. The rolling impulse is not part of it (LMGC90's 2D contacts
/// have two components), but it enters r*.
struct Lmgc90Sums {
  double n = 0, wrwr = 0, dvdv = 0, dvdvrr = 0, wrr = 0, dvor = 0;  ///< summed over the ranks
  double max_dvdv = 0, max_dvdvrr = 0;                              ///< maxima over the ranks
  double change = 0;  ///< sum (r - r*).W (r - r*): for the round-off floor
};
struct Lmgc90Check {
  Real quad_dv = 0, maxm_dv = 0, quad_dvr = 0, maxm_dvr = 0, mean_dvor = 0;
  bool converged() const { return quad_dv < 1 && quad_dvr < 1 && std::abs(mean_dvor) < 1; }
  /// From the sums at tolerance tol; all 0 when no contact carries an impulse.
  static Lmgc90Check from(const Lmgc90Sums& s, Real tol);
};

/// Which features the sweep kernel must handle.
struct KernelFeatures {
  bool rolling = false;   ///< some law has mu_r > 0
  bool cohesion = false;  ///< bonds or residual adhesion
  /// a dynamic wall with unequal axis masses: a contact with it whose normal is not along an
  /// axis has W_nt != 0, which the general local solve handles (chosen per contact: W_nt = 0
  /// exactly on a flat wall along an axis, and on every disk-disk contact)
  bool coupled = false;
  /// some law has rho_n > 0: impacts from an open gap switch on within the sweep
  /// (ContactSolve::open_shift), which the general local solve handles (chosen per contact)
  bool impacts = false;
};

/// The settings of a step's solve. `method` chooses the solver (solver/methods.hpp); the
/// stopping settings (tolerance, the caps, check_every) hold for every method, the sweep
/// order, relaxation and kernel for NLGS only.
struct NlgsSettings {
  Method method = Method::nlgs;
  Criterion criterion = Criterion::residual;
  Real tolerance = 1e-4;
  /// With the sum_n or quad criterion, a step also needs its contact-law residual (the
  /// `residual` measure) at or below this guard before it counts as converged; the sweeps go
  /// on until it holds or max_sweeps is reached. 0 turns the guard off.
  Real residual_guard = 1e-3;
  int max_sweeps = 10000;
  int min_sweeps = 1;
  int check_every = 1;
  bool shuffled = false;
  std::uint64_t seed = 12345;
  Real relaxation = 1.0;
  /// every contact through the general local solve (laws::solve_local), all features on: the
  /// reference the specialised kernels are checked against
  bool force_full_kernel = false;
};

/// The outcome of one solve.
struct SolveReport {
  int sweeps = 0;
  bool converged = false;
  Real crit_sum_n = 0;  ///< thesis criterion at the last sweep
  Real crit_quad = 0;   ///< quad measure at the last check
  Lmgc90Check lmgc90;   ///< LMGC90's measures at the last check (criterion lmgc90 only)
  Real residual = 0;    ///< contact-law residual at the end
  Real gluing = 0;      ///< relative interface gluing error at the last check (0 in serial)
  std::int64_t not_converged_steps = 0;   ///< running count over the run
  std::int64_t guard_extended_steps = 0;  ///< running count: steps the guard made sweep longer
};

/// Absolute floor of the convergence measures: changes and residuals this small relative to
/// the step's velocity scales are round-off (bodies moving together, a pile at rest), and a
/// step whose measures are below it has converged whatever the relative tolerance.
constexpr Real kRoundOffFloor = 1024 * std::numeric_limits<Real>::epsilon();

/// The step's scales behind the absolute floor, summed over this rank's contacts: [0] the
/// number of contacts, [1] sum N (the warm start), [2] sum p and [3] sum p^2 W_nn, with per
/// contact p = u / W_nn + |N| + |T| (u: the bodies' speeds at the contact plus the shifts),
/// the impulse that changes its relative velocity by the bodies' own speeds. A change of sum N
/// below kRoundOffFloor * sums[2], or a W-norm sum below kRoundOffFloor^2 * sums[3], is
/// round-off. `speed` is scratch. Shared by every method, so that they stop alike.
void round_off_sums(const std::vector<contacts::ContactSolve>& contacts, const SolverBodies& bodies,
                    std::vector<Real>& speed, double sums[4]);

/// The run's counts of steps, whichever method solves them (checkpointed with Nlgs).
struct StepCounters {
  std::int64_t not_converged = 0;   ///< steps that reached the iteration cap
  std::int64_t guard_extended = 0;  ///< steps the residual guard made sweep longer
};

class Nlgs {
 public:
  Nlgs(NlgsSettings settings, KernelFeatures features);
  const NlgsSettings& settings() const { return settings_; }
  /// A new stopping tolerance from the next solve on (> 0).
  void set_tolerance(Real tolerance);
  const KernelFeatures& features() const { return features_; }
  /// Changes the features the kernel must handle (e.g. when membrane links are added).
  void set_features(const KernelFeatures& features) { features_ = features; }
  std::string kernel_name() const;
  /// Saves or loads the run's counters (the features follow from the scene's laws and walls).
  void checkpoint(core::Archive& ar) {
    ar.tag("nlgs");
    ar(counters_.not_converged, counters_.guard_extended);
  }
  /// The run's step counters (shared with the other methods, solver/methods.hpp).
  StepCounters& counters() { return counters_; }

  /// Solves the contact problem in place: impulses in `contacts`, velocities in `bodies`
  /// (which must hold the free velocities plus the current impulses' contribution).
  /// `step` seeds the shuffled order. Logs a warning when the cap is reached.
  /// With a coupling (parallel run), every sweep is followed by the interface averaging and
  /// the measures are reduced over the ranks; convergence also needs the gluing error below
  /// the tolerance. Collective when `coupling` is given.
  SolveReport solve(contacts::ContactList& contacts, SolverBodies& bodies, std::int64_t step,
                    Coupling* coupling = nullptr);

  /// One sweep over all contacts in list order (tests and benchmarks). Returns sum N.
  Real sweep(std::vector<contacts::ContactSolve>& contacts, SolverBodies& bodies);
  /// One sweep in the order of `order`, a schedule of this contact list: the same iterates
  /// as the list order, faster once the schedule is paid for (repeated sweeps of one list).
  Real sweep(std::vector<contacts::ContactSolve>& contacts, SolverBodies& bodies,
             const std::vector<std::uint32_t>& order);
  /// The sweep order: the contacts in list order, except that a contact sharing a moving
  /// body with the one before it is swapped with the next contact when that one shares a
  /// moving body with neither. Gauss-Seidel gives the same iterates as in list order (the
  /// swapped updates touch disjoint bodies) while consecutive updates can overlap in the
  /// core. Must be recomputed when the list or the bodies' fixed/moving status changes.
  void schedule(const std::vector<contacts::ContactSolve>& contacts, const SolverBodies& bodies,
                std::vector<std::uint32_t>& order);
  /// Relative contact-law residual of the current iterate (no update).
  static Real residual(const std::vector<contacts::ContactSolve>& contacts,
                       const SolverBodies& bodies, bool rolling);
  /// The residual's numerator and denominator over this rank's contacts.
  static void residual_sums(const std::vector<contacts::ContactSolve>& contacts,
                            const SolverBodies& bodies, bool rolling, double& num, double& den);
  /// LMGC90's check sums over this rank's contacts (no update).
  static void lmgc90_sums(const std::vector<contacts::ContactSolve>& contacts,
                          const SolverBodies& bodies, bool rolling, Lmgc90Sums& sums);
  /// The residual with sums reduced over the ranks (collective when coupling != nullptr).
  static Real global_residual(const std::vector<contacts::ContactSolve>& contacts,
                              const SolverBodies& bodies, bool rolling, Coupling* coupling);
  /// Adds the contribution of the impulses to the velocities: v += M^-1 H^T r.
  static void apply_impulses(const std::vector<contacts::ContactSolve>& contacts,
                             SolverBodies& bodies);

 private:
  NlgsSettings settings_;
  KernelFeatures features_;
  StepCounters counters_;
  std::vector<std::uint32_t> order_;         // the sweep order of the current list
  std::vector<std::int64_t> schedule_ends_;  // schedule(): moving bodies per contact
  std::vector<Real> speeds_;                 // solve(): |v| of each body, for the scales
};

}  // namespace talus::solver
