// The parallel NLGS of a run (docs/architecture.md: partition, interface bodies with split
// masses, gluing to the average after every sweep), applied to a saved contact problem so
// that it can be compared with the serial sweeps and a global solver on the same problem.
//
// Every rank reads the whole (small) problem; the disks are partitioned by the same weighted
// recursive coordinate bisection as a run (domain::recursive_bisection, weights 1 + contacts
// per disk), a contact belongs to the owner of its disk i, and a body touched by the
// contacts of m ranks has a copy on each with mass and inertia divided by m. The copies are
// glued by one allreduce over the interface bodies (a run uses neighbour messages; the
// numerics are the same: sum of the copies, divided by m).
#pragma once

#include <vector>

#include "talus/parallel/environment.hpp"
#include "talus/problem/contact_problem.hpp"
#include "talus/solver/coupling.hpp"

namespace talus::problem {

class ProblemDdm final : public solver::Coupling {
 public:
  /// Collective. `warm`: the impulses to start from, one per problem contact.
  ProblemDdm(const ContactProblem& p, const std::vector<contacts::ContactSolve>& warm,
             parallel::Comm comm);
  ProblemDdm(const ProblemDdm&) = delete;
  ProblemDdm& operator=(const ProblemDdm&) = delete;

  /// This rank's contacts, with Delassus blocks from the split masses.
  std::vector<contacts::ContactSolve>& contacts() { return contacts_; }
  /// Problem index of each of this rank's contacts.
  const std::vector<std::size_t>& ids() const { return ids_; }
  /// The bodies as this rank sees them (split masses; glued start velocities).
  solver::SolverBodies& bodies() { return bodies_; }
  /// Bodies whose velocity this rank counts in global sums (each body on exactly one rank).
  const std::vector<char>& counted_bodies() const { return counted_; }
  std::size_t n_interface() const { return interface_.size(); }
  /// Puts impulses into the problem's contact order on every rank (collective).
  std::vector<contacts::ContactSolve> gather_contacts(const ContactProblem& p);
  /// Recomputes the bodies' velocities from the free ones and the current impulses (each
  /// copy its contacts' share, then glued; collective). The sweeps update the velocities
  /// incrementally, v += M^-1 H^T dr, and the round-off of those updates accumulates: after
  /// millions of sweeps the velocities are no longer the impulses' own (on the biaxial
  /// problem 1.5e-8 of the step's velocity change after 8.3 million sweeps), and a residual
  /// measured on them is not that of the impulses.
  void rebuild_bodies();

  void sum(double* values, int n) override;
  void max(double* values, int n) override;
  void gather(std::vector<GlobalId>& ids) override;
  void begin_step(solver::Simulation&) override;
  void build_interface(const solver::Simulation&, solver::SolverBodies&) override;
  void average_interface(solver::SolverBodies& bodies, double& glue) override;
  void end_step(solver::Simulation&, std::vector<double>&, std::vector<double>&) override;

 private:
  parallel::Comm comm_;
  int rank_ = 0, size_ = 1;
  std::vector<contacts::ContactSolve> contacts_;
  std::vector<std::size_t> ids_;
  solver::SolverBodies bodies_;
  std::vector<Vec2> free_v_;  ///< the problem's free velocities
  std::vector<Real> free_w_;
  std::vector<char> counted_, touched_;
  std::vector<Index> interface_;  ///< bodies with m >= 2 (the same list on every rank)
  std::vector<int> multiplicity_;
  std::vector<double> buffer_;
};

}  // namespace talus::problem
