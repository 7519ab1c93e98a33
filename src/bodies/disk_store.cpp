#include "talus/bodies/disk_store.hpp"

#include <algorithm>

#include "talus/core/error.hpp"

namespace talus::bodies {

Index DiskStore::add(GlobalId global_id, const Vec2& position, Real radius, Real density,
                     int material, Real angle, const Vec2& velocity, Real omega) {
  TALUS_REQUIRE(n_local_ == size(), "owned disks must be added before ghosts");
  TALUS_REQUIRE(radius > 0 && density > 0,
                "disk " << global_id << ": radius and density must be > 0");
  const Real mass = density * kPi * radius * radius;
  position_.push_back(position);
  velocity_.push_back(velocity);
  angle_.push_back(angle);
  omega_.push_back(omega);
  radius_.push_back(radius);
  mass_.push_back(mass);
  inertia_.push_back(0.5 * mass * radius * radius);
  material_.push_back(material);
  global_id_.push_back(global_id);
  external_force_.push_back(Vec2::Zero());
  external_torque_.push_back(0.0);
  return n_local_++;
}

Real DiskStore::min_radius() const {
  if (n_local_ == 0) return 0.0;
  return *std::min_element(radius_.begin(), radius_.begin() + n_local_);
}

Real DiskStore::max_radius() const {
  if (n_local_ == 0) return 0.0;
  return *std::max_element(radius_.begin(), radius_.begin() + n_local_);
}

Real DiskStore::kinetic_energy() const {
  Real e = 0.0;
  for (Index k = 0; k < n_local_; ++k)
    e += 0.5 * (mass_[k] * velocity_[k].squaredNorm() + inertia_[k] * omega_[k] * omega_[k]);
  return e;
}

}  // namespace talus::bodies
