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
  /// adds to `glue` this rank's share of the mass-weighted squared jumps
  /// sum_k m_k |v_k - v_mean|^2 before the averaging (rotations weighted by the inertias): its
  /// sum over the ranks is the gluing error.
  virtual void average_interface(SolverBodies& bodies, double& glue) = 0;
  /// The same gluing with the dynamic walls' reduction left to the caller, who fuses it with
  /// its own (the convergence check's): the interface disks are glued here and their jumps
  /// added to `glue`; the walls' local terms go to walls[0, wall_glue_values()), which the
  /// caller sums over the ranks and hands to glue_walls(). The default has no such terms.
  virtual int wall_glue_values() const { return 0; }
  virtual void average_interface_deferred(SolverBodies& bodies, double& glue, double* walls) {
    (void)walls;
    average_interface(bodies, glue);
  }
  /// Sets the walls' copies from `summed` (the walls' terms summed over the ranks) and
  /// returns their gluing error, already summed over the ranks.
  virtual double glue_walls(SolverBodies& bodies, const double* summed) {
    (void)bodies;
    (void)summed;
    return 0;
  }
  /// The largest speed of a disk or wall over all ranks at the last begin_step, which needed
  /// it for the ghosts' reach; handed out once per begin_step (true), so that the step's
  /// detection does not reduce it again; false when there is none to hand out.
  virtual bool take_speed_max(Real& v_max) {
    (void)v_max;
    return false;
  }
  /// After the positions are integrated: sums `sums` and takes the maxima of `maxima` over
  /// the ranks, in place, in the one reduction that also serves the coupling's own end of the
  /// step; then moves disks that left this rank's subdomain to their new owners (with their
  /// contacts), and repartitions when the load imbalance exceeds the threshold.
  virtual void end_step(Simulation& sim, std::vector<double>& sums,
                        std::vector<double>& maxima) = 0;
};

}  // namespace talus::solver
