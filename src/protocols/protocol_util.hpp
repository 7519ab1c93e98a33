// Helpers shared by the protocols (src/protocols only): scene look-ups, sample disks, walls.
#pragma once

#include <string>
#include <vector>

#include "talus/bodies/disk_store.hpp"
#include "talus/bodies/wall.hpp"
#include "talus/scenes/scene_spec.hpp"
#include "talus/solver/simulation.hpp"

namespace talus::protocols::detail {

/// The [[laws]] entry of the pair (a, b) in either order, or nullptr.
const scenes::PairLawSpec* find_law(const scenes::SceneSpec& spec, const std::string& a,
                                    const std::string& b);
/// The disks of a sample (centres and radii indexed by global id), all of one material and
/// density: this rank's share of them (disk k on rank k mod n_ranks, in id order) and the
/// sizes of the whole sample.
struct SampleDisks {
  bodies::DiskStore disks;  ///< this rank's share
  Real area = 0;            ///< m^2 per m: sum of pi r^2 over all the disks
  Real mean_d = 0;          ///< m: mean diameter
  Real r_min = 1.0;         ///< m: smallest radius (1 when there is no disk)
};
SampleDisks distribute_disks(const std::vector<Vec2>& centres, const std::vector<Real>& radii,
                             Real density, int material, int rank, int n_ranks);
/// The same with a density and a material per disk (the slope's layers).
SampleDisks distribute_disks(const std::vector<Vec2>& centres, const std::vector<Real>& radii,
                             const std::vector<Real>& density, const std::vector<int>& material,
                             int rank, int n_ranks);

/// Sums `v[0..n)` over the ranks in place (the simulation's coupling; nothing on one rank).
/// Collective.
void global_sum(solver::Simulation& sim, double* v, int n);
/// Mass-weighted rms speed of the disks (m/s), over all ranks. Collective.
Real rms_speed(solver::Simulation& sim);
/// The step cap of a protocol's run: solver.steps, else ceil(duration / dt), else none
/// (INT64_MAX).
std::int64_t step_cap(const scenes::SolverSpec& s);
/// A fixed wall along the points (m): a segment for two, a polyline for more (the wall lines
/// of a cross-section or of a prepared slope).
bodies::Wall fixed_line_wall(const std::string& name, const std::vector<Vec2>& points,
                             int material);
/// Throws the InputError of a prepared file (`file`) made from other settings of the scene's
/// [section] (at `line`) than `wanted`, naming the differing lines; nothing when `made` is
/// `wanted`.
void require_same_preparation(const std::string& made, const std::string& wanted,
                              const std::string& scene_file, int line, const std::string& section,
                              const std::string& file);
/// A horizontal segment wall from x0 to x1 at height y (m), normal +y; mass in kg/m.
bodies::Wall segment_wall(const std::string& name, Real x0, Real x1, Real y, int material,
                          bodies::AxisDrive dx = {}, bodies::AxisDrive dy = {}, Real mass = 0);

}  // namespace talus::protocols::detail
