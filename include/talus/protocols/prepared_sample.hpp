// The one loader of a prepared sample (`talus prepare`, protocols/preparation.hpp) for every
// test that runs on one (the biaxial test, the simple shear test): reads the [sample] file,
// checks that it was made from the scene's [sample] settings and is of the kind the test
// needs (between walls, or periodic), and keeps this rank's share of its disks.
#pragma once

#include <string>

#include "talus/bodies/disk_store.hpp"
#include "talus/prep/sample_file.hpp"
#include "talus/protocols/preparation.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// A prepared sample as a test starts from it.
struct LoadedSample {
  prep::PreparedSample sample;  ///< the whole file, on every rank (the test keeps what it needs)
  bodies::DiskStore disks;      ///< this rank's share: disk k on rank k mod n_ranks, in id order
  Real area = 0;                ///< m^2 per m: sum of pi r^2 over all the disks
  Real mean_d = 0;              ///< m: mean diameter
  Real r_min = 1.0;             ///< m: smallest radius
  int material = 0;             ///< index of sample.material
  int wall_material = 0;        ///< index of sample.wall_material
};

/// Loads the scene's prepared sample for a test. `periodic`: the kind the test needs;
/// `wrong_kind`: the message when the sample is of the other kind (reported at
/// "sample.periodic"). Throws InputError (on every rank alike) when the file is missing or
/// unreadable, was made from other [sample] settings (naming the differing lines), or is of
/// the wrong kind. Not collective (no communication).
LoadedSample load_prepared_sample(const scenes::SceneSpec& scene, bool periodic,
                                  const std::string& wrong_kind, int rank, int n_ranks);

}  // namespace talus::protocols
