#include "talus/protocols/operations.hpp"

namespace talus::protocols {

void ramp_wall_velocity(solver::Simulation& sim, int wall, int axis, Real target, Real ramp_time) {
  bodies::AxisDrive drive;
  drive.kind = bodies::AxisDrive::Kind::velocity;
  drive.value = target;
  drive.ramp_time = ramp_time;
  drive.start = sim.time();
  drive.initial = sim.walls()[static_cast<std::size_t>(wall)].velocity()[axis];
  sim.set_wall_drive(wall, axis, drive);
}

void push_wall(solver::Simulation& sim, int wall, int axis, Real force) {
  bodies::AxisDrive drive;
  drive.kind = bodies::AxisDrive::Kind::force;
  drive.value = force;
  sim.set_wall_drive(wall, axis, drive);
}

void damp_velocities(solver::Simulation& sim, Real fraction) {
  const Real keep = 1 - fraction;
  if (keep == 1) return;
  auto& d = sim.disks();
  for (Index k = 0; k < d.n_local(); ++k) {
    d.velocity()[k] *= keep;
    d.omega()[k] *= keep;
  }
  for (auto& w : sim.walls()) w.velocity() *= keep;
}

}  // namespace talus::protocols
