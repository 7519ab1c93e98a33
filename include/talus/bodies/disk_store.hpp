// DiskStore: the disks of one rank, struct of arrays, owned disks first then ghosts.
// Units: positions m, velocities m/s, angles rad, angular velocities rad/s, radii m,
// masses kg/m, inertia kg m^2/m, forces N/m, torques N.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "talus/core/archive.hpp"
#include "talus/core/types.hpp"

namespace talus::bodies {

/// Everything about one disk, for migration and ghost exchange (15 doubles when packed).
struct DiskRecord {
  GlobalId global_id = 0;
  Vec2 position = Vec2::Zero(), velocity = Vec2::Zero(), external_force = Vec2::Zero();
  Real angle = 0, omega = 0, radius = 0, mass = 0, inertia = 0, external_torque = 0;
  int material = 0;
  /// Storage order: the owned disks are kept sorted by (order_key, global_id); 0 until the
  /// run reorders its disks (solver::Simulation::reorder_disks: a Z-order key of the position).
  Real order_key = 0;
  static constexpr int kPacked = 15;
  void pack(std::vector<double>& out) const;
  /// Reads kPacked doubles at `in`.
  static DiskRecord unpack(const double* in);
};

class DiskStore {
 public:
  /// Appends an owned disk (before any ghost is added) and returns its local index.
  Index add(GlobalId global_id, const Vec2& position, Real radius, Real density, int material,
            Real angle = 0.0, const Vec2& velocity = Vec2::Zero(), Real omega = 0.0);

  /// The full record of disk k (owned or ghost).
  DiskRecord record(Index k) const;
  /// Appends an owned disk from a record; only before ghosts are added.
  Index add_owned(const DiskRecord& r);
  /// Appends a ghost (a copy of a disk owned by another rank).
  Index add_ghost(const DiskRecord& r);
  /// Removes every ghost.
  void clear_ghosts();
  /// Keeps the owned disks whose `keep` flag is set (ghosts must have been cleared), in
  /// storage order (sort_owned).
  void keep_owned(const std::vector<char>& keep);
  /// Sorts the owned disks into storage order, by (order key, global id): by global id while
  /// every key is 0 (ghosts must have been cleared).
  void sort_owned();
  /// Sets the owned disks' order keys (n_local() values) and sorts them by the new keys.
  void reorder_owned(const std::vector<Real>& keys);
  /// Local index of the owned disk with global id g, or -1: a binary search over the ids while
  /// the owned disks are stored by id (no reordering), else over an index by id; which one is
  /// decided, and the index built, at the first look-up after a change of the owned disks.
  Index find_owned(GlobalId g) const;

  /// Owned disks (indices [0, n_local)).
  Index n_local() const { return n_local_; }
  /// Owned plus ghost disks.
  Index size() const { return static_cast<Index>(radius_.size()); }

  // Per-disk arrays; size() entries each. Ghost entries are written only by the exchange.
  std::vector<Vec2>& position() { return position_; }
  const std::vector<Vec2>& position() const { return position_; }
  std::vector<Vec2>& velocity() { return velocity_; }
  const std::vector<Vec2>& velocity() const { return velocity_; }
  std::vector<Real>& angle() { return angle_; }
  const std::vector<Real>& angle() const { return angle_; }
  std::vector<Real>& omega() { return omega_; }
  const std::vector<Real>& omega() const { return omega_; }
  const std::vector<Real>& radius() const { return radius_; }
  const std::vector<Real>& mass() const { return mass_; }
  const std::vector<Real>& inertia() const { return inertia_; }
  const std::vector<int>& material() const { return material_; }
  /// A disk's material may change during a run (the landslide's weakened disks): set it on
  /// owned disks; the ghosts get it with their records.
  std::vector<int>& material() { return material_; }
  const std::vector<GlobalId>& global_id() const { return global_id_; }
  const std::vector<Real>& order_key() const { return order_key_; }
  /// Imposed external force (N/m) and torque (N), constant over the run unless changed.
  std::vector<Vec2>& external_force() { return external_force_; }
  const std::vector<Vec2>& external_force() const { return external_force_; }
  std::vector<Real>& external_torque() { return external_torque_; }
  const std::vector<Real>& external_torque() const { return external_torque_; }

  /// Smallest and largest radius of the owned disks (0 when empty).
  Real min_radius() const;
  Real max_radius() const;
  /// Kinetic energy of the owned disks (J/m).
  Real kinetic_energy() const;

  /// Saves or loads the whole store (checkpoints are taken between steps, without ghosts).
  void checkpoint(core::Archive& ar) {
    ar.tag("disks-2");  // 2: with the order keys
    ar(n_local_, position_, velocity_, external_force_, angle_, omega_, radius_, mass_, inertia_,
       external_torque_, material_, global_id_, order_key_);
    if (ar.loading()) owned_changed();
  }

 private:
  Index n_local_ = 0;
  std::vector<Vec2> position_, velocity_, external_force_;
  std::vector<Real> angle_, omega_, radius_, mass_, inertia_, external_torque_;
  std::vector<int> material_;
  std::vector<GlobalId> global_id_;
  std::vector<Real> order_key_;
  // find_owned, derived at its first look-up after a change of the owned disks: a binary
  // search over the ids while they are increasing, else over an index by id.
  enum class Lookup : std::uint8_t { stale, by_id, indexed };
  mutable Lookup lookup_ = Lookup::stale;
  mutable std::vector<std::pair<GlobalId, Index>> id_index_;
  void owned_changed() { lookup_ = Lookup::stale; }
};

}  // namespace talus::bodies
