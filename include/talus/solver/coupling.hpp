// What the solver needs from a domain decomposition, as an interface so that the solver
// never calls MPI itself (domain::Decomposition implements it; a serial run has none).
// Every member function is collective: all ranks call it in the same order.
#pragma once

#include <vector>

#include "talus/core/types.hpp"

namespace talus::solver {

class Simulation;
struct SolverBodies;

class Coupling {
 public:
  virtual ~Coupling() = default;
  /// Sums `n` values over the ranks, in place (the result is identical on every rank).
  virtual void sum(double* values, int n) = 0;
  /// Maximum over the ranks, in place.
  virtual void max(double* values, int n) = 0;
  /// Replaces `ids` by the concatenation of every rank's, in rank order.
  virtual void gather(std::vector<GlobalId>& ids) = 0;
  /// At the start of a step (and before creating bonds): refreshes the ghosts from their
  /// owners' current state, so that changes made between steps (imposed velocities, loads)
  /// are seen by every copy.
  virtual void begin_step(Simulation& sim) = 0;
  /// After the contacts of this step are known: finds the interface bodies (disks touched
  /// by contacts of m >= 2 ranks; dynamic walls are shared by all ranks) and divides their
  /// masses and inertias by m in `bodies` (loads are split the same way, so free velocities
  /// are unchanged).
  virtual void build_interface(const Simulation& sim, SolverBodies& bodies) = 0;
  /// Sets every copy of an interface body to the average of the copies (the gluing step);
  /// adds to `glue` the mass-weighted squared jumps sum_k m_k |v_k - v_mean|^2 before the
  /// averaging, summed over all ranks (rotations weighted by the inertias).
  virtual void average_interface(SolverBodies& bodies, double& glue) = 0;
  /// After the positions are integrated: moves disks that left this rank's subdomain to
  /// their new owners (with their contacts), and repartitions when the load imbalance
  /// exceeds the threshold.
  virtual void end_step(Simulation& sim) = 0;
};

}  // namespace talus::solver
