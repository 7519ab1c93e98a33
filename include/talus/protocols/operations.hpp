// Small operations that protocols are built from: a wall drive ramped from the wall's current
// velocity, a force on a wall, the quiet-steps criterion of a static state, velocity damping,
// the membranes' confining load. Each works on this rank's part of the simulation and needs no
// communication.
#pragma once

#include <cstdint>
#include <vector>

#include "talus/core/types.hpp"
#include "talus/solver/simulation.hpp"

namespace talus::protocols {

/// The quiet-steps criterion: a state is static after `needed` consecutive quiet steps.
struct QuietSteps {
  std::int64_t needed = 1;
  std::int64_t count = 0;  ///< consecutive quiet steps so far (saved by checkpoints)
  /// Counts this step, quiet or not; true when the last `needed` steps were all quiet.
  bool observe(bool quiet) {
    count = quiet ? count + 1 : 0;
    return count >= needed;
  }
};

/// From now on, axis `axis` of wall `wall` moves at a velocity (m/s) ramped linearly from its
/// current velocity to `target` over `ramp_time` (s) (no jump in the wall's speed). The
/// kernel features follow (Simulation::set_wall_drive). Every rank calls it alike.
void ramp_wall_velocity(solver::Simulation& sim, int wall, int axis, Real target, Real ramp_time);

/// A constant force (N/m) on axis `axis` of wall `wall` (which needs a mass), from the coming
/// step on. Every rank calls it alike.
void push_wall(solver::Simulation& sim, int wall, int axis, Real force);

/// Velocity damping: removes `fraction` (in [0, 1)) of every owned disk's velocity and spin and
/// of every wall's velocity (numerical damping of a relaxation; ghosts get theirs with their
/// records). Nothing when fraction is 0.
void damp_velocities(solver::Simulation& sim, Real fraction);

/// The membranes' confining load (docs/model.md "Biaxial test"): on each side, the pressure
/// `p` (N/m) over the height y_top - y_floor shared among that side's loaded disks sorted by
/// height (prep::membrane_forces; ties by slot), pushing them inwards (+x on side 0, the left,
/// -x on side 1). The loaded disks are given by slot: `slot_of_id[global id]` is a disk's slot
/// (-1: not loaded), `slot_y[slot]` its height and `slot_side[slot]` its side, gathered over
/// all ranks (every rank passes the same). Sets the owned loaded disks' external forces (the
/// others keep theirs) and returns the sum of the force magnitudes over both sides.
Real apply_membrane_loads(solver::Simulation& sim, const std::vector<int>& slot_of_id,
                          const std::vector<Real>& slot_y, const std::vector<int>& slot_side,
                          Real y_floor, Real y_top, Real p);

}  // namespace talus::protocols
