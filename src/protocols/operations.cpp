#include "talus/protocols/operations.hpp"

#include <algorithm>

#include "talus/prep/membrane.hpp"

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

Real apply_membrane_loads(solver::Simulation& sim, const std::vector<int>& slot_of_id,
                          const std::vector<Real>& slot_y, const std::vector<int>& slot_side,
                          Real y_floor, Real y_top, Real p) {
  std::vector<Real> force(slot_y.size(), 0.0);
  Real total = 0;
  for (int side = 0; side < 2; ++side) {
    std::vector<std::size_t> order;
    for (std::size_t k = 0; k < slot_y.size(); ++k)
      if (slot_side[k] == side) order.push_back(k);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return slot_y[a] < slot_y[b] || (slot_y[a] == slot_y[b] && a < b);
    });
    std::vector<Real> y;
    for (std::size_t k : order) y.push_back(slot_y[k]);
    const std::vector<Real> f = prep::membrane_forces(y, y_floor, y_top, p);
    for (std::size_t k = 0; k < order.size(); ++k) {
      force[order[k]] = side == 0 ? f[k] : -f[k];
      total += f[k];
    }
  }
  auto& d = sim.disks();
  for (Index k = 0; k < d.n_local(); ++k) {
    const int s = slot_of_id[static_cast<std::size_t>(d.global_id()[k])];
    if (s >= 0) d.external_force()[k] = Vec2(force[static_cast<std::size_t>(s)], 0);
  }
  return total;
}

}  // namespace talus::protocols
