#include "talus/analysis/skeleton.hpp"

#include <limits>

#include "talus/core/error.hpp"

namespace talus::analysis {

SkeletonResult compute_skeleton(std::span<const Real> radii,
                                std::span<const ContactSample> contacts, Real volume,
                                const SkeletonSettings& settings) {
  TALUS_REQUIRE(volume > 0, "skeleton: the volume (area) must be > 0, got " << volume);
  const auto n = static_cast<std::int64_t>(radii.size());
  const auto nan = std::numeric_limits<Real>::quiet_NaN();

  SkeletonResult r;
  r.disks = n;
  r.in_skeleton.assign(radii.size(), 1);
  r.contact_in_skeleton.assign(contacts.size(), 0);

  // Counted contacts, degrees, and the incidence lists (CSR) of the disk-disk contacts.
  std::vector<std::int64_t> degree(radii.size(), 0);
  std::vector<std::size_t> start(radii.size() + 1, 0);
  auto check_id = [n](GlobalId id) {
    TALUS_REQUIRE(id >= 0 && id < n, "skeleton: disk id " << id << " not in [0, " << n << ")");
  };
  auto counted = [&](const ContactSample& c) {
    return force_carrying(c, settings.force_threshold) && (!c.wall || settings.count_wall_contacts);
  };
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const ContactSample& c = contacts[k];
    if (!counted(c)) continue;
    check_id(c.i);
    ++degree[static_cast<std::size_t>(c.i)];
    if (c.wall) {
      ++r.wall_contacts;
      continue;
    }
    check_id(c.j);
    TALUS_REQUIRE(c.i != c.j, "skeleton: contact of disk " << c.i << " with itself");
    ++degree[static_cast<std::size_t>(c.j)];
    ++start[static_cast<std::size_t>(c.i) + 1];
    ++start[static_cast<std::size_t>(c.j) + 1];
    ++r.disk_contacts;
  }
  for (std::size_t d = 0; d < radii.size(); ++d) start[d + 1] += start[d];
  std::vector<std::size_t> incident(start.back());  // contact indices
  {
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for (std::size_t k = 0; k < contacts.size(); ++k) {
      const ContactSample& c = contacts[k];
      if (!counted(c) || c.wall) continue;
      incident[fill[static_cast<std::size_t>(c.i)]++] = k;
      incident[fill[static_cast<std::size_t>(c.j)]++] = k;
    }
  }
  for (std::size_t d = 0; d < radii.size(); ++d) {
    if (degree[d] == 0) ++r.without_contact;
  }

  // Repeated removal of the disks with fewer than 2 contacts.
  std::vector<std::size_t> queue;
  std::vector<std::uint8_t> queued(radii.size(), 0);
  for (std::size_t d = 0; d < radii.size(); ++d) {
    if (degree[d] < 2) {
      queue.push_back(d);
      queued[d] = 1;
    }
  }
  std::vector<std::uint8_t> contact_removed(contacts.size(), 0);
  while (!queue.empty()) {
    const std::size_t d = queue.back();
    queue.pop_back();
    r.in_skeleton[d] = 0;
    for (std::size_t e = start[d]; e < start[d + 1]; ++e) {
      const std::size_t k = incident[e];
      if (contact_removed[k]) continue;
      contact_removed[k] = 1;
      const auto i = static_cast<std::size_t>(contacts[k].i);
      const auto j = static_cast<std::size_t>(contacts[k].j);
      const std::size_t other = (i == d) ? j : i;
      --degree[other];
      if (degree[other] < 2 && !queued[other]) {
        queued[other] = 1;
        queue.push_back(other);
      }
    }
  }

  // Skeleton counts and solid fractions.
  Real area = 0, skeleton_area = 0;
  for (std::size_t d = 0; d < radii.size(); ++d) {
    const Real a = kPi * radii[d] * radii[d];
    area += a;
    if (r.in_skeleton[d]) {
      skeleton_area += a;
      ++r.skeleton_disks;
    }
  }
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const ContactSample& c = contacts[k];
    if (!counted(c) || !r.in_skeleton[static_cast<std::size_t>(c.i)]) continue;
    if (c.wall) {
      ++r.skeleton_wall_contacts;
    } else if (r.in_skeleton[static_cast<std::size_t>(c.j)]) {
      ++r.skeleton_disk_contacts;
    } else {
      continue;
    }
    r.contact_in_skeleton[k] = 1;
  }
  r.z =
      n > 0 ? static_cast<Real>(2 * r.disk_contacts + r.wall_contacts) / static_cast<Real>(n) : nan;
  r.z_skeleton = r.skeleton_disks > 0
                     ? static_cast<Real>(2 * r.skeleton_disk_contacts + r.skeleton_wall_contacts) /
                           static_cast<Real>(r.skeleton_disks)
                     : nan;
  r.floating_fraction =
      n > 0 ? static_cast<Real>(n - r.skeleton_disks) / static_cast<Real>(n) : nan;
  r.nu = area / volume;
  r.nu_skeleton = skeleton_area / volume;
  return r;
}

}  // namespace talus::analysis
