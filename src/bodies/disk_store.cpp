#include "talus/bodies/disk_store.hpp"

#include <algorithm>
#include <numeric>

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
  order_key_.push_back(0.0);
  owned_changed();
  return n_local_++;
}

void DiskRecord::pack(std::vector<double>& out) const {
  const double v[kPacked] = {static_cast<double>(global_id),
                             position.x(),
                             position.y(),
                             velocity.x(),
                             velocity.y(),
                             external_force.x(),
                             external_force.y(),
                             angle,
                             omega,
                             radius,
                             mass,
                             inertia,
                             external_torque,
                             static_cast<double>(material),
                             order_key};
  out.insert(out.end(), v, v + kPacked);
}

DiskRecord DiskRecord::unpack(const double* in) {
  DiskRecord r;
  r.global_id = static_cast<GlobalId>(in[0]);
  r.position = Vec2(in[1], in[2]);
  r.velocity = Vec2(in[3], in[4]);
  r.external_force = Vec2(in[5], in[6]);
  r.angle = in[7];
  r.omega = in[8];
  r.radius = in[9];
  r.mass = in[10];
  r.inertia = in[11];
  r.external_torque = in[12];
  r.material = static_cast<int>(in[13]);
  r.order_key = in[14];
  return r;
}

DiskRecord DiskStore::record(Index k) const {
  DiskRecord r;
  r.global_id = global_id_[k];
  r.position = position_[k];
  r.velocity = velocity_[k];
  r.external_force = external_force_[k];
  r.angle = angle_[k];
  r.omega = omega_[k];
  r.radius = radius_[k];
  r.mass = mass_[k];
  r.inertia = inertia_[k];
  r.external_torque = external_torque_[k];
  r.material = material_[k];
  r.order_key = order_key_[k];
  return r;
}

namespace {
template <class T>
void push(std::vector<T>& v, const T& x) {
  v.push_back(x);
}
}  // namespace

Index DiskStore::add_ghost(const DiskRecord& r) {
  push(position_, r.position);
  push(velocity_, r.velocity);
  push(angle_, r.angle);
  push(omega_, r.omega);
  push(radius_, r.radius);
  push(mass_, r.mass);
  push(inertia_, r.inertia);
  push(material_, r.material);
  push(global_id_, r.global_id);
  push(external_force_, r.external_force);
  push(external_torque_, r.external_torque);
  push(order_key_, r.order_key);
  return size() - 1;
}

Index DiskStore::add_owned(const DiskRecord& r) {
  TALUS_REQUIRE(n_local_ == size(), "owned disks must be added before ghosts");
  add_ghost(r);
  owned_changed();
  return n_local_++;
}

void DiskStore::clear_ghosts() {
  const std::size_t n = static_cast<std::size_t>(n_local_);
  position_.resize(n);
  velocity_.resize(n);
  angle_.resize(n);
  omega_.resize(n);
  radius_.resize(n);
  mass_.resize(n);
  inertia_.resize(n);
  material_.resize(n);
  global_id_.resize(n);
  external_force_.resize(n);
  external_torque_.resize(n);
  order_key_.resize(n);
}

void DiskStore::keep_owned(const std::vector<char>& keep) {
  TALUS_REQUIRE(n_local_ == size(), "clear the ghosts before removing owned disks");
  DiskStore kept;
  for (Index k = 0; k < n_local_; ++k)
    if (keep[k]) kept.add_owned(record(k));
  *this = std::move(kept);
  sort_owned();
}

void DiskStore::sort_owned() {
  TALUS_REQUIRE(n_local_ == size(), "clear the ghosts before sorting");
  std::vector<Index> order(n_local_);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](Index a, Index b) {
    return order_key_[a] < order_key_[b] ||
           (order_key_[a] == order_key_[b] && global_id_[a] < global_id_[b]);
  });
  if (!std::is_sorted(order.begin(), order.end())) {
    DiskStore sorted;
    for (Index k : order) sorted.add_owned(record(k));
    *this = std::move(sorted);
  }
  owned_changed();
}

Index DiskStore::find_owned(GlobalId g) const {
  const auto end = global_id_.begin() + n_local_;
  if (lookup_ == Lookup::stale) {
    lookup_ = std::is_sorted(global_id_.begin(), end) ? Lookup::by_id : Lookup::indexed;
    id_index_.clear();
    if (lookup_ == Lookup::indexed) {
      id_index_.resize(static_cast<std::size_t>(n_local_));
      for (Index k = 0; k < n_local_; ++k)
        id_index_[static_cast<std::size_t>(k)] = {global_id_[k], k};
      std::sort(id_index_.begin(), id_index_.end());
    }
  }
  if (lookup_ == Lookup::by_id) {
    const auto it = std::lower_bound(global_id_.begin(), end, g);
    return it != end && *it == g ? static_cast<Index>(it - global_id_.begin()) : -1;
  }
  const auto it =
      std::lower_bound(id_index_.begin(), id_index_.end(), std::pair<GlobalId, Index>{g, -1});
  return it != id_index_.end() && it->first == g ? it->second : -1;
}

void DiskStore::reorder_owned(const std::vector<Real>& keys) {
  TALUS_REQUIRE(n_local_ == size(), "clear the ghosts before reordering");
  TALUS_REQUIRE(keys.size() == static_cast<std::size_t>(n_local_),
                "reorder_owned: one key per owned disk");
  std::copy(keys.begin(), keys.end(), order_key_.begin());
  sort_owned();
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
