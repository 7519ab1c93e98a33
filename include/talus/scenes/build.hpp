// Turning a SceneSpec into a runnable simulation: disks (explicit, from files, generated),
// walls, the law table and the solver settings.
#pragma once

#include <memory>
#include <vector>

#include "talus/scenes/scene_spec.hpp"
#include "talus/solver/simulation.hpp"

namespace talus::scenes {

/// Everything a run needs beyond the simulation state.
struct RunPlan {
  std::unique_ptr<solver::Simulation> simulation;
  std::int64_t n_steps = 0;   ///< steps to run
  bool create_bonds = false;  ///< create bonds once, before step `bond_step` + 1
  std::int64_t bond_step = 0;
  OutputSpec output;
  ParallelSpec parallel;  ///< domain decomposition settings (used on more than one rank)
};

/// Index of the material `name` in spec.materials; InputError naming `line` and `key` if none.
int material_index(const SceneSpec& spec, const std::string& name, int line, const char* key);
/// The law table of the scene's [[laws]].
contacts::LawTable law_table(const SceneSpec& spec);
/// Time-stepping settings; the default alert distance is 0.1 r_min (m).
solver::StepSettings step_settings(const SceneSpec& spec, Real r_min);
/// NLGS settings of a [solver] section.
solver::NlgsSettings nlgs_settings(const SolverSpec& solver);

/// Diameters for a generator: `count` values in [d_min, d_max] from the seeded generator,
/// uniform by volume fraction ("uniform_volume": density of d proportional to 1/d^2) or
/// uniform in d ("uniform").
std::vector<Real> sample_diameters(const DiskGeneratorSpec& gen);

/// Builds the run. Disks get global ids in this order: explicit disks, file disks,
/// generated disks (generator by generator). Throws InputError for a generator that cannot
/// place its disks, naming its line. With `n_shares` > 1 the simulation keeps only the disks
/// whose global id % n_shares == share (a parallel run's starting share, before the
/// partition moves them to their owners); the disk list of the scene itself is built whole.
RunPlan build_run(const SceneSpec& spec, int share = 0, int n_shares = 1);

}  // namespace talus::scenes
