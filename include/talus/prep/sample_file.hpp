// Prepared samples: the state at the end of a preparation (deposition, relaxation, membrane
// selection), saved as a small HDF5 file so that one prepared sample serves every run of a
// study, as in the thesis. Layout in docs/output.md ("Prepared sample files").
//
// Written by one rank (serial HDF5 calls on rank 0 only), as "<path>.tmp" renamed into place,
// so a failed preparation never leaves a half-written sample. Read by every rank.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "talus/core/types.hpp"

namespace talus::prep {

struct PreparedSample {
  std::vector<Vec2> position;  ///< m, disk centres, row = global id
  std::vector<Real> radius;    ///< m
  std::string material;        ///< the disks' material name
  Real density = 0;            ///< kg/m^2
  /// Walls at the end of the relaxation (m): lateral walls (the periodic interval when
  /// periodic), floor and top wall.
  Real x_left = 0, x_right = 0, y_floor = 0, y_top = 0;
  bool periodic = false;  ///< periodic along x over [x_left, x_right]: no membranes
  /// Membrane chains (global ids, floor to top) along the left and right walls.
  std::vector<GlobalId> membrane_left, membrane_right;
  /// Disks against the lateral walls outside the chains (loaded, not linked).
  std::vector<GlobalId> loose_left, loose_right;
  Real packing_fraction = 0;         ///< disk area / box area at the end of the relaxation
  Real coordination = 0;             ///< Z: mean number of force-carrying contacts per disk
  Real coordination_nonrattler = 0;  ///< Z over disks with >= 2 force-carrying contacts
  std::int64_t relaxation_steps = 0;
  Real relaxation_time = 0;     ///< s
  Real deposition_seconds = 0;  ///< wall-clock time of the geometric deposition (s)
  std::string preparation;      ///< the resolved [sample] section (TOML) that made it
  std::string talus_version;    ///< version+hash of the talus that made it
};

/// A disk on two of a sample's membrane lists (membrane_left, membrane_right, loose_left,
/// loose_right: `first` < `second`, in that order), which no sample may have.
struct DiskOnTwoLists {
  GlobalId disk = -1;
  int first = 0, second = 0;
};
/// The lists' names in messages, in that order ("left membrane", ...).
extern const char* const kMembraneListNames[4];
/// The first disk on two lists, or nullopt. Every id must be in [0, number of disks).
std::optional<DiskOnTwoLists> disk_on_two_lists(const PreparedSample& sample);

/// Writes the sample to `path` (through "<path>.tmp"). Serial: call on one rank only.
/// Throws RuntimeError on an I/O failure (the temporary file is removed).
void write_sample(const std::string& path, const PreparedSample& sample);

/// Reads a sample. Throws InputError naming the file when it is missing, not HDF5, or not a
/// talus prepared sample (or a dataset is missing or inconsistent).
PreparedSample read_sample(const std::string& path);

}  // namespace talus::prep
