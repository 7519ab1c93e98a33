// One time step's contact problem, saved from a run so that solvers can be compared on it
// outside the time stepping (issue 6): the bodies' free velocities and inverse masses, and
// the contacts with their local Delassus blocks, formal-velocity shifts, laws and the
// warm-start impulses the run's solver started from. In the notation of docs/model.md:
//
//   u = H v + shift,  v = v_free + M^-1 H^T r,  so  u = b + W r  with  b = H v_free + shift,
//   W = H M^-1 H^T, and the contact laws (Signorini with adhesion, Coulomb, rolling friction)
//   relate u and r contact by contact.
//
// The problem is self-contained: it holds everything the NLGS sweep and a global solver
// need, and nothing of the scene. Files: io (problem/problem_file.hpp), format in
// docs/output.md ("Saved contact problems").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "talus/contacts/contact_list.hpp"
#include "talus/core/types.hpp"
#include "talus/solver/delassus.hpp"
#include "talus/solver/nlgs.hpp"

namespace talus::solver {
class Simulation;
}

namespace talus::problem {

struct ContactProblem {
  std::string source;     ///< where it comes from (scene file, or a description)
  std::int64_t step = 0;  ///< the run's step (1 for the first step)
  Real dt = 0;            ///< s
  Index n_disks = 0;      ///< bodies [0, n_disks) are disks, the rest walls
  solver::KernelFeatures features;
  std::vector<Vec2> position;  ///< disks' centres at the start of the step (m)
  std::vector<Real> radius;    ///< disks' radii (m)
  /// Free velocities (v, w) and inverse masses of every body (disks, then walls).
  solver::SolverBodies free;
  /// The contacts; rn, rt, rs hold the warm start.
  std::vector<contacts::ContactSolve> contacts;
  std::vector<Real> lever;                 ///< l per contact (m): r_i + r_j, or r_i on a wall
  std::vector<contacts::ContactKey> keys;  ///< the run's contact keys

  std::size_t n_bodies() const { return free.size(); }
  std::size_t n_contacts() const { return contacts.size(); }
};

/// The problem of the step being solved, from a Simulation's problem hook (see
/// Simulation::set_problem_hook): `bodies` holds v_free + M^-1 H^T r_warm, which is undone.
/// Serial runs only (a rank's share is not the whole problem): throws otherwise.
ContactProblem capture(const solver::Simulation& sim, const contacts::ContactList& list,
                       const solver::SolverBodies& bodies);

/// Checks sizes, indices and finiteness; throws InputError naming `where` and the first
/// offending contact or body.
void validate(const ContactProblem& p, const std::string& where);

/// The bodies at the start of a solve from the impulses in `contacts`:
/// v = v_free + M^-1 H^T r.
solver::SolverBodies start_bodies(const ContactProblem& p,
                                  const std::vector<contacts::ContactSolve>& contacts);

/// A solution of a problem: impulses per contact and the resulting velocities.
struct Solution {
  std::vector<Real> rn, rt, rs;  ///< per contact (N s/m, N s/m, N s)
  std::vector<Vec2> v;           ///< per body (m/s)
  std::vector<Real> w;           ///< per body (rad/s)
  std::string method;            ///< how it was computed
  Real residual = 0;             ///< contact-law residual of the solution
  std::int64_t iterations = 0;   ///< sweeps or solver iterations
};

/// The solution held by a set of contacts and bodies.
Solution solution_of(const std::vector<contacts::ContactSolve>& contacts,
                     const solver::SolverBodies& bodies);

/// Error measures of an iterate against a reference solution (all relative, dimensionless).
struct Errors {
  Real impulse = 0;   ///< |r - r*| / |r*| over (N, T, S / l)
  Real velocity = 0;  ///< |v - v*|_M / |v* - v_free|_M (kinetic norm over the moving bodies)
  Real residual = 0;  ///< relative contact-law residual (natural map, W-norm), see Nlgs
};

/// The sums behind Errors over a subset of contacts and bodies (so that ranks can add
/// theirs): [0] |dr|^2, [1] |r*|^2, [2] |dv|_M^2, [3] |v* - v_free|_M^2, [4] residual
/// numerator, [5] residual denominator. `count_body[b]` says whether body b is counted here.
/// `blocks` holds the contacts with the problem's own (unsplit) Delassus blocks, used for
/// the residual; impulses are taken from `iterate`.
void error_sums(const ContactProblem& p, const std::vector<contacts::ContactSolve>& iterate,
                const std::vector<std::size_t>& contact_ids, const solver::SolverBodies& bodies,
                const std::vector<char>& count_body, const Solution& reference, double sums[6]);
Errors errors_from_sums(const double sums[6]);

/// Serial convenience: every contact and body.
Errors errors(const ContactProblem& p, const std::vector<contacts::ContactSolve>& iterate,
              const solver::SolverBodies& bodies, const Solution& reference);

}  // namespace talus::problem
