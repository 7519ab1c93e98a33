#include "talus/scenes/build.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <unordered_map>

#include "talus/core/error.hpp"

namespace talus::scenes {

namespace {

bodies::AxisDrive drive_of(const AxisDriveSpec& s) {
  bodies::AxisDrive d;
  switch (s.kind) {
    case AxisDriveSpec::Kind::fixed:
      d.kind = bodies::AxisDrive::Kind::fixed;
      break;
    case AxisDriveSpec::Kind::velocity:
      d.kind = bodies::AxisDrive::Kind::velocity;
      break;
    case AxisDriveSpec::Kind::force:
      d.kind = bodies::AxisDrive::Kind::force;
      break;
    case AxisDriveSpec::Kind::pressure:
      d.kind = bodies::AxisDrive::Kind::pressure;
      break;
  }
  d.value = s.value;
  d.ramp_time = s.ramp_time;
  return d;
}

/// Random sequential addition into a box, largest disks first, with a uniform grid to test
/// overlaps against the disks already placed (explicit ones included).
void place_generated(const SceneSpec& spec, const DiskGeneratorSpec& gen,
                     std::vector<std::pair<Vec2, Real>>& placed, std::vector<DiskSpec>& out) {
  std::vector<Real> d = sample_diameters(gen);
  std::sort(d.begin(), d.end(), std::greater<>());
  std::mt19937_64 rng(gen.seed * 0x9E3779B97F4A7C15ull + 1);
  Real d_max = gen.d_max;
  for (const auto& p : placed) d_max = std::max(d_max, 2 * p.second);
  // Cells at least the largest diameter (the overlap test looks one cell around) and at least
  // a millionth of the box (a box of 1 m with d = 1e-320 m would ask for 1e320 cells); indices
  // relative to the box's corner and clamped, so that no value overflows the 64-bit keys (two
  // far cells sharing a clamped key only cost extra exact distance tests).
  const Real extent = std::max(gen.x_max - gen.x_min, gen.y_max - gen.y_min);
  const Real h = std::max(d_max, extent * 1e-6);
  constexpr Real kCellLimit = 1 << 30;
  auto cell = [&](Real v, Real origin) {
    const Real c = std::floor((v - origin) / h);
    return static_cast<std::int64_t>(std::isnan(c) ? 0 : std::clamp(c, -kCellLimit, kCellLimit));
  };
  auto key = [](std::int64_t cx, std::int64_t cy) {
    return static_cast<std::int64_t>((static_cast<std::uint64_t>(cx) << 32) ^
                                     (static_cast<std::uint64_t>(cy) & 0xffffffffu));
  };
  std::unordered_map<std::int64_t, std::vector<int>> grid;
  auto cell_key = [&](const Vec2& x) {
    return key(cell(x.x(), gen.x_min), cell(x.y(), gen.y_min));
  };
  for (std::size_t k = 0; k < placed.size(); ++k)
    grid[cell_key(placed[k].first)].push_back(static_cast<int>(k));
  const bool periodic = spec.periodic.enabled;
  const Real lx = spec.periodic.x_max - spec.periodic.x_min;
  auto overlaps = [&](const Vec2& x, Real r) {
    const std::int64_t cy = cell(x.y(), gen.y_min);
    for (int shift = -1; shift <= 1; ++shift) {
      if (!periodic && shift != 0) continue;
      const Vec2 xs = x + Vec2(shift * lx, 0);
      const std::int64_t sx = cell(xs.x(), gen.x_min);
      for (std::int64_t a = sx - 1; a <= sx + 1; ++a)
        for (std::int64_t b = cy - 1; b <= cy + 1; ++b) {
          auto it = grid.find(key(a, b));
          if (it == grid.end()) continue;
          for (int k : it->second) {
            const Real rr = r + placed[k].second;
            if ((placed[k].first - xs).squaredNorm() < rr * rr) return true;
          }
        }
    }
    return false;
  };
  std::uniform_real_distribution<Real> u(0.0, 1.0);
  for (std::size_t k = 0; k < d.size(); ++k) {
    const Real r = 0.5 * d[k];
    const Real x0 = periodic ? gen.x_min : gen.x_min + r, x1 = periodic ? gen.x_max : gen.x_max - r;
    const Real y0 = gen.y_min + r, y1 = gen.y_max - r;
    bool ok = false;
    for (int attempt = 0; attempt < gen.max_attempts && !ok; ++attempt) {
      Vec2 x(x0 + (x1 - x0) * u(rng), y0 + (y1 - y0) * u(rng));
      if (x1 < x0 || y1 < y0) break;
      if (periodic && x.x() >= gen.x_max) x.x() = gen.x_min;
      if (overlaps(x, r)) continue;
      ok = true;
      grid[cell_key(x)].push_back(static_cast<int>(placed.size()));
      placed.emplace_back(x, r);
      DiskSpec ds;
      ds.position = x;
      ds.radius = r;
      ds.material = gen.material;
      ds.line = gen.line;
      out.push_back(ds);
    }
    if (!ok) {
      std::ostringstream os;
      os << "could place only " << k << " of " << gen.count << " disks after " << gen.max_attempts
         << " attempts for the next one (d = " << d[k]
         << " m): the box is too small for this count; enlarge the box, lower count or raise "
            "max_attempts";
      throw InputError({Diagnostic{spec.source_file, gen.line, "generate.count", os.str()}});
    }
  }
}

}  // namespace

int material_index(const SceneSpec& spec, const std::string& name, int line, const char* key) {
  for (std::size_t k = 0; k < spec.materials.size(); ++k)
    if (spec.materials[k].name == name) return static_cast<int>(k);
  throw InputError({Diagnostic{spec.source_file, line, key, "unknown material '" + name + "'"}});
}

contacts::LawTable law_table(const SceneSpec& spec) {
  contacts::LawTable laws(static_cast<int>(spec.materials.size()));
  for (const auto& l : spec.pair_laws) {
    contacts::PairLaw p;
    static_cast<laws::PairLawParams&>(p) = l;  // every part's parameters
    laws.set(material_index(spec, l.material_a, l.line, "laws.a"),
             material_index(spec, l.material_b, l.line, "laws.b"), p);
  }
  return laws;
}

solver::StepSettings step_settings(const SceneSpec& spec, Real r_min) {
  solver::StepSettings step;
  step.dt = spec.solver.dt;
  step.theta = spec.solver.theta;
  step.gravity = spec.gravity;
  step.alert_distance = spec.solver.alert_distance;
  if (step.alert_distance <= 0) step.alert_distance = 0.1 * (r_min > 0 ? r_min : 1.0);
  step.detection_skin =
      spec.solver.detection_skin < 0 ? step.alert_distance : spec.solver.detection_skin;
  step.reorder_every = spec.solver.reorder_every < 0 ? solver::StepSettings::kReorderAuto
                                                     : spec.solver.reorder_every;
  return step;
}

solver::NlgsSettings nlgs_settings(const SolverSpec& s) {
  solver::NlgsSettings nlgs;
  nlgs.method = solver::find_method(s.method).value_or(solver::kMethods[0]).method;
  nlgs.criterion = s.criterion == "quad"       ? solver::Criterion::quad
                   : s.criterion == "residual" ? solver::Criterion::residual
                   : s.criterion == "lmgc90"   ? solver::Criterion::lmgc90
                                               : solver::Criterion::sum_n;
  nlgs.tolerance = s.tolerance;
  nlgs.residual_guard = s.residual_guard;
  nlgs.max_sweeps = s.max_sweeps;
  nlgs.min_sweeps = s.min_sweeps;
  nlgs.check_every = s.check_every;
  nlgs.shuffled = s.order == "shuffled";
  nlgs.seed = s.seed;
  nlgs.relaxation = s.relaxation;
  nlgs.force_full_kernel = s.kernel == "full";
  return nlgs;
}

std::vector<Real> sample_diameters(const DiskGeneratorSpec& gen) {
  std::mt19937_64 rng(gen.seed);
  std::uniform_real_distribution<Real> u(0.0, 1.0);
  std::vector<Real> d(static_cast<std::size_t>(gen.count));
  const Real a = 1.0 / gen.d_min, b = 1.0 / gen.d_max;
  for (auto& v : d) {
    const Real s = u(rng);
    if (gen.d_max == gen.d_min)
      v = gen.d_min;
    else if (gen.distribution == "uniform")
      v = gen.d_min + s * (gen.d_max - gen.d_min);
    else  // uniform by volume (area) fraction: p(d) ~ 1/d^2, inverse CDF
      v = 1.0 / (a - s * (a - b));
  }
  return d;
}

RunPlan build_run(const SceneSpec& spec, int share, int n_shares) {
  TALUS_REQUIRE(n_shares >= 1 && share >= 0 && share < n_shares, "bad disk share");
  // Disks in id order: explicit, files, generated.
  std::vector<DiskSpec> all = spec.disks;
  all.insert(all.end(), spec.file_disks.begin(), spec.file_disks.end());
  std::vector<std::pair<Vec2, Real>> placed;
  for (const auto& d : all) placed.emplace_back(d.position, d.radius);
  for (const auto& g : spec.disk_generators) place_generated(spec, g, placed, all);

  for (const auto& l : spec.loads)
    if (l.first < 0 || l.last >= static_cast<std::int64_t>(all.size()) || l.first > l.last)
      throw InputError(
          {Diagnostic{spec.source_file, l.line, "loads",
                      "disk ids " + std::to_string(l.first) + ".." + std::to_string(l.last) +
                          " out of range [0, " + std::to_string(all.size()) + ")"}});
  bodies::DiskStore disks;
  for (std::size_t k = 0; k < all.size(); ++k) {
    if (static_cast<int>(k % static_cast<std::size_t>(n_shares)) != share) continue;
    const DiskSpec& d = all[k];
    const int m = material_index(spec, d.material, d.line, "material");
    const Index local = disks.add(static_cast<GlobalId>(k), d.position, d.radius,
                                  spec.materials[m].density, m, d.angle, d.velocity, d.omega);
    for (const auto& l : spec.loads) {
      const auto g = static_cast<std::int64_t>(k);
      if (g < l.first || g > l.last) continue;
      disks.external_force()[local] += l.force;
      disks.external_torque()[local] += l.torque;
    }
  }
  // The smallest radius of the whole sample (every rank builds the same list).
  Real r_min = 0;
  for (const auto& d : all) r_min = r_min == 0 ? d.radius : std::min(r_min, d.radius);

  std::vector<bodies::Wall> walls;
  for (const auto& w : spec.walls) {
    const int m = material_index(spec, w.material, w.line, "walls.material");
    const auto shape = w.shape == WallSpec::Shape::line      ? bodies::Wall::Shape::line
                       : w.shape == WallSpec::Shape::segment ? bodies::Wall::Shape::segment
                                                             : bodies::Wall::Shape::polyline;
    walls.emplace_back(w.name, shape, w.points, w.normal, m, drive_of(w.drive_x),
                       drive_of(w.drive_y), w.mass);
  }

  contacts::LawTable laws = law_table(spec);

  geometry::PeriodicBox box;
  if (spec.periodic.enabled) box = geometry::PeriodicBox(spec.periodic.x_min, spec.periodic.x_max);

  const solver::StepSettings step = step_settings(spec, r_min);
  const solver::NlgsSettings nlgs = nlgs_settings(spec.solver);
  const auto& s = spec.solver;

  RunPlan plan;
  plan.simulation = std::make_unique<solver::Simulation>(std::move(disks), std::move(walls),
                                                         std::move(laws), box, step, nlgs);
  plan.n_steps =
      s.steps > 0 ? s.steps : static_cast<std::int64_t>(std::ceil(s.duration / s.dt - 1e-9));
  plan.create_bonds = spec.bonds.enabled;
  plan.bond_step = spec.bonds.at_step;
  plan.output = spec.output;
  plan.parallel = spec.parallel;
  return plan;
}

}  // namespace talus::scenes
