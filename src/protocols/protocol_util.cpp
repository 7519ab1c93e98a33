#include "protocol_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <sstream>

#include "talus/core/error.hpp"

#include "talus/core/build_info.hpp"
#include "talus/core/files.hpp"

namespace talus::protocols::detail {

const scenes::PairLawSpec* find_law(const scenes::SceneSpec& spec, const std::string& a,
                                    const std::string& b) {
  for (const auto& l : spec.pair_laws)
    if ((l.material_a == a && l.material_b == b) || (l.material_a == b && l.material_b == a))
      return &l;
  return nullptr;
}

SampleDisks distribute_disks(const std::vector<Vec2>& centres, const std::vector<Real>& radii,
                             Real density, int material, int rank, int n_ranks) {
  return distribute_disks(centres, radii, std::vector<Real>(radii.size(), density),
                          std::vector<int>(radii.size(), material), rank, n_ranks);
}

SampleDisks distribute_disks(const std::vector<Vec2>& centres, const std::vector<Real>& radii,
                             const std::vector<Real>& density, const std::vector<int>& material,
                             int rank, int n_ranks) {
  SampleDisks out;
  Real sum_d = 0;
  if (!radii.empty()) out.r_min = radii[0];
  for (std::size_t k = 0; k < radii.size(); ++k) {
    const Real r = radii[k];
    out.area += kPi * r * r;
    sum_d += 2 * r;
    out.r_min = std::min(out.r_min, r);
    if (static_cast<int>(k % static_cast<std::size_t>(n_ranks)) != rank) continue;
    out.disks.add(static_cast<GlobalId>(k), centres[k], r, density[k], material[k]);
  }
  out.mean_d = sum_d / static_cast<Real>(radii.size());
  return out;
}

void global_sum(solver::Simulation& sim, double* v, int n) {
  if (sim.coupling()) sim.coupling()->sum(v, n);
}

Real rms_speed(solver::Simulation& sim) {
  const auto& d = sim.disks();
  double s[2] = {0, 0};
  for (Index k = 0; k < d.n_local(); ++k) {
    s[0] += d.mass()[k] * d.velocity()[k].squaredNorm();
    s[1] += d.mass()[k];
  }
  global_sum(sim, s, 2);
  return s[1] > 0 ? std::sqrt(s[0] / s[1]) : 0.0;
}

std::int64_t step_cap(const scenes::SolverSpec& s) {
  if (s.steps > 0) return s.steps;
  if (s.duration > 0) return static_cast<std::int64_t>(std::ceil(s.duration / s.dt - 1e-9));
  return std::numeric_limits<std::int64_t>::max();
}

bodies::Wall segment_wall(const std::string& name, Real x0, Real x1, Real y, int material,
                          bodies::AxisDrive dx, bodies::AxisDrive dy, Real mass) {
  return bodies::Wall(name, bodies::Wall::Shape::segment, {Vec2(x0, y), Vec2(x1, y)}, Vec2(0, 1),
                      material, dx, dy, mass);
}

bodies::Wall fixed_line_wall(const std::string& name, const std::vector<Vec2>& points,
                             int material) {
  return bodies::Wall(
      name, points.size() == 2 ? bodies::Wall::Shape::segment : bodies::Wall::Shape::polyline,
      points, Vec2(0, 1), material, bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
}

void require_same_preparation(const std::string& made, const std::string& wanted,
                              const std::string& scene_file, int line, const std::string& section,
                              const std::string& file) {
  if (made == wanted) return;
  // Name the differing lines, so the user sees which setting changed.
  std::istringstream a(made), b(wanted);
  std::string la, lb, diff;
  while (std::getline(a, la) && std::getline(b, lb))
    if (la != lb) diff += "\n  " + section + " file: " + la + "   scene: " + lb;
  throw InputError({Diagnostic{
      scene_file, line, section,
      "the prepared " + section + " " + file + " was made from other [" + section +
          "] settings:" + (diff.empty() ? std::string(" (format differs)") : diff) +
          "\n  run `talus prepare` again, or point " + section + ".file at another file"}});
}

}  // namespace talus::protocols::detail
