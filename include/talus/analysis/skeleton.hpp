// Coordination, floating particles and the force-carrying skeleton (thesis chapter 4).
//
// Input: N disks with ids 0..N-1 (their radii) and the gathered contact list (every rank's
// contacts: the pruning is a graph algorithm on the whole list). Only force-carrying
// contacts count: fn > force_threshold (default 0). A disk-disk contact (i, j) adds one to
// the contact number of i and of j; a wall contact (i, wall) adds one to that of i when
// count_wall_contacts (default) -- a wall is a fixed support that is never pruned, so a
// chain of disks between two walls carries force and stays in the skeleton. With
// count_wall_contacts = false wall contacts are ignored everywhere (pruning and Z).
// Several contacts between the same two disks (periodic images in a tiny box) count apiece.
// Positions are not needed: the pruning is purely topological.
//
// Pruning: a disk with fewer than 2 force-carrying contacts cannot be in equilibrium under
// non-zero forces without gravity (rattler, floating particle). Such disks are removed
// repeatedly, each removal lowering its neighbours' counts, until every remaining disk has
// >= 2 contacts among the remaining disks and the walls: the 2-core of the contact graph
// with the walls as never-removed nodes. This removes the "dead branches" too: a chain
// hanging on one contact loses its free end, then the next disk, ..., up to the disk it hangs
// on. A loop attached to the rest by a single contact (a bridge) has >= 2 contacts per disk
// and is kept: the pruning does not cut bridges.
//
// Results (V the area of the sample, m^2):
//  - Z = (2 N_dd + N_w) / N: the mean number of force-carrying contacts per disk (N_dd
//    disk-disk, N_w wall contacts; = 2 N_c / N without walls);
//  - floating fraction = (N - N') / N, N' the skeleton's disks;
//  - Z' = (2 N'_dd + N'_w) / N' over the skeleton (NaN when N' = 0);
//  - nu = sum pi r^2 / V over all disks, nu' = the same over the skeleton.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "talus/analysis/contact_sample.hpp"

namespace talus::analysis {

struct SkeletonSettings {
  Real force_threshold = 0;         ///< force-carrying: fn > force_threshold (N/m)
  bool count_wall_contacts = true;  ///< wall contacts count for the disk's contact number
};

struct SkeletonResult {
  std::vector<std::uint8_t> in_skeleton;          ///< per disk: 1 if in the skeleton
  std::vector<std::uint8_t> contact_in_skeleton;  ///< per contact given: 1 if force-carrying
                                                  ///< (and counted) between skeleton bodies
  std::int64_t disks = 0;                         ///< N
  std::int64_t disk_contacts = 0;                 ///< N_dd, force-carrying disk-disk contacts
  std::int64_t wall_contacts = 0;                 ///< N_w (0 when wall contacts are not counted)
  std::int64_t without_contact = 0;               ///< disks with no force-carrying contact at all
  std::int64_t skeleton_disks = 0;                ///< N'
  std::int64_t skeleton_disk_contacts = 0;        ///< N'_dd
  std::int64_t skeleton_wall_contacts = 0;        ///< N'_w
  Real z = 0;                                     ///< (2 N_dd + N_w) / N (NaN when N = 0)
  Real z_skeleton = 0;                            ///< (2 N'_dd + N'_w) / N' (NaN when N' = 0)
  Real floating_fraction = 0;                     ///< (N - N') / N
  Real nu = 0;                                    ///< solid fraction of all disks
  Real nu_skeleton = 0;                           ///< solid fraction of the skeleton's disks
};

/// `radii[k]` is the radius of disk k (m); contacts name disks by i, j in 0..N-1.
/// `volume` is the area V (m^2, > 0).
SkeletonResult compute_skeleton(std::span<const Real> radii,
                                std::span<const ContactSample> contacts, Real volume,
                                const SkeletonSettings& settings = {});

}  // namespace talus::analysis
