#include "talus/protocols/slope.hpp"

#include "protocol_util.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/geology/cross_section.hpp"
#include "talus/io/h5md_writer.hpp"
#include "talus/io/run_layout.hpp"
#include "talus/laws/line_strength.hpp"
#include "talus/prep/deposition.hpp"
#include "talus/prep/slope_file.hpp"
#include "talus/protocols/operations.hpp"

namespace talus::protocols {

namespace fs = std::filesystem;

using detail::distribute_disks;
using detail::find_law;
using detail::global_sum;
using detail::rms_speed;

// ---- the [slope] section --------------------------------------------------------------------

namespace {

/// Reads a table of names -> materials ([slope.layers], [slope.walls]): every key one of
/// `names`, every one of `names` given, every value a defined material.
void read_name_table(io::SectionReader& r, const char* key, const std::vector<std::string>& names,
                     const char* what, const scenes::SceneSpec& scene,
                     std::map<std::string, std::string>& out) {
  auto t = r.table(key);
  if (!t) {
    if (!r.has(key))
      r.error(key, std::string("missing: a table ") + what + " name = material for every " + what +
                       " of the cross-section");
    return;
  }
  std::set<std::string> known(names.begin(), names.end()), materials;
  for (const auto& m : scene.materials) materials.insert(m.name);
  for (const std::string& k : t->keys()) {
    if (!known.count(k)) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      t->error(k, std::string("the cross-section has no ") + what + " '" + k + "' (its " + what +
                      "s: " + list + ")");
      continue;
    }
    std::string m;
    if (!t->string(k, m)) continue;
    if (!materials.count(m)) {
      t->error(k, "unknown material '" + m + "'");
      continue;
    }
    out[k] = m;
  }
  for (const std::string& n : names)
    if (!t->has(n)) t->error_here(std::string("no material for the ") + what + " '" + n + "'");
}

}  // namespace

std::shared_ptr<scenes::ProtocolSection> read_slope_section(io::SectionReader& r,
                                                            const scenes::SceneSpec& scene) {
  using io::closed;
  using io::ge;
  using io::gt;
  auto spec = std::make_shared<SlopeSpec>();
  SlopeSpec& v = *spec;
  r.check_keys({"cross_section", "file", "d_min", "d_max", "distribution", "seed", "layers",
                "walls", "settling", "summary"});
  for (const char* other :
       {"sample", "disks", "generate", "disk_file", "walls", "loads", "periodic"})
    if (r.root_has(other))
      r.error_at_root(other, other,
                      "not allowed with [slope]: the slope's disks come from its deposition and "
                      "its walls from the cross-section's lines");
  if (!(scene.gravity.x() == 0 && scene.gravity.y() < 0))
    r.error_here(
        "needs gravity = [0, -g] with g > 0: the slope is deposited by a fall along -y "
        "and settles under gravity (the cross-section's y is up)");
  if (r.require("file") && r.string("file", v.file) && v.file.empty())
    r.error("file", "must not be empty");
  r.string("summary", v.summary);
  if (r.require("d_min")) r.real("d_min", v.d_min, gt(0));
  v.d_max = v.d_min;
  r.real("d_max", v.d_max, gt(0));
  if (v.d_min > 0 && v.d_max < v.d_min) r.error("d_max", "must be >= d_min");
  r.choice("distribution", v.distribution, {"uniform_volume", "uniform"});
  r.unsigned64("seed", v.seed);
  if (auto t = r.table("settling")) {
    t->check_keys({"dt", "max_steps", "min_steps", "static_velocity", "static_steps", "damping",
                   "wall_friction", "wall_rolling_friction", "hold_steps", "hold_displacement"});
    t->real("dt", v.settle_dt, ge(0));
    t->integer("max_steps", v.max_steps, ge(1));
    t->integer("min_steps", v.min_steps, ge(0));
    t->real("static_velocity", v.static_velocity, gt(0));
    t->integer("static_steps", v.static_steps, ge(1));
    t->real("damping", v.damping, io::Range{0.0, 1.0, false, true});
    t->real("wall_friction", v.wall_friction, ge(0));
    t->real("wall_rolling_friction", v.wall_rolling_friction, ge(0));
    t->integer("hold_steps", v.hold_steps, ge(0));
    t->real("hold_displacement", v.hold_displacement, gt(0));
  }
  // The cross-section: read and checked now, so that `talus check` reports its problems.
  if (!r.require("cross_section") || !r.string("cross_section", v.cross_section)) return spec;
  fs::path path(v.cross_section);
  if (path.is_relative()) path = fs::path(scene.source_file).parent_path() / path;
  v.cross_section_path = path.lexically_normal().string();
  std::optional<geology::CrossSection> cs;
  try {
    cs = geology::read_cross_section(v.cross_section_path);
  } catch (const InputError& e) {
    for (const Diagnostic& d : e.diagnostics())
      r.error("cross_section", d.file + (d.key.empty() ? "" : ": " + d.key) + ": " + d.message);
    return spec;
  }
  std::vector<std::string> layers, walls;
  for (const geology::Feature* f : cs->layers()) layers.push_back(f->name);
  for (const geology::Feature* f : cs->walls()) walls.push_back(f->name);
  try {
    (void)cs->layers_outline();
  } catch (const InputError& e) {
    for (const Diagnostic& d : e.diagnostics()) r.error("cross_section", d.file + ": " + d.message);
  }
  read_name_table(r, "layers", layers, "layer", scene, v.layer_materials);
  read_name_table(r, "walls", walls, "wall line", scene, v.wall_materials);
  // Every pair that can touch needs a law: the layers' materials with each other and with the
  // wall materials.
  std::set<std::string> lm, wm;
  for (const auto& [k, m] : v.layer_materials) lm.insert(m);
  for (const auto& [k, m] : v.wall_materials) wm.insert(m);
  std::set<std::pair<std::string, std::string>> missing;
  for (const std::string& a : lm) {
    for (const std::string& b : lm)
      if (!find_law(scene, a, b)) missing.insert(std::minmax(a, b));
    for (const std::string& b : wm)
      if (!find_law(scene, a, b)) missing.insert(std::minmax(a, b));
  }
  for (const auto& [a, b] : missing)
    r.error_here("no [[laws]] entry for the materials '" + a + "' and '" + b +
                 "' (layers and wall lines of the slope touch); add [[laws]] a = \"" + a +
                 "\" b = \"" + b + "\"");
  return spec;
}

std::string SlopeSpec::resolved_toml() const {
  using io::toml_integer;
  using io::toml_real;
  using io::toml_string;
  std::ostringstream os;
  os << "[slope]\ncross_section = " << toml_string(cross_section)
     << "\nfile = " << toml_string(file) << "\nd_min = " << toml_real(d_min)
     << "\nd_max = " << toml_real(d_max) << "\ndistribution = " << toml_string(distribution)
     << "\nseed = " << seed << "\nsummary = " << toml_string(summary) << "\n[slope.layers]\n";
  for (const auto& [k, m] : layer_materials)
    os << toml_string(k) << " = " << toml_string(m) << "\n";
  os << "[slope.walls]\n";
  for (const auto& [k, m] : wall_materials) os << toml_string(k) << " = " << toml_string(m) << "\n";
  os << "[slope.settling]\ndt = " << toml_real(settle_dt)
     << "\nmax_steps = " << toml_integer(max_steps) << "\nmin_steps = " << toml_integer(min_steps)
     << "\nstatic_velocity = " << toml_real(static_velocity)
     << "\nstatic_steps = " << toml_integer(static_steps) << "\ndamping = " << toml_real(damping)
     << "\nwall_friction = " << toml_real(wall_friction)
     << "\nwall_rolling_friction = " << toml_real(wall_rolling_friction)
     << "\nhold_steps = " << toml_integer(hold_steps)
     << "\nhold_displacement = " << toml_real(hold_displacement) << "\n";
  return os.str();
}

// ---- the preparation ------------------------------------------------------------------------

namespace {

/// What the preparation knows of every disk (the same on every rank).
struct SlopeLayout {
  geology::CrossSection section;
  std::vector<Vec2> outline;        ///< the layers' union
  std::vector<Vec2> centres;        ///< deposited, by global id
  std::vector<Real> radii;          ///< by global id
  std::vector<std::int64_t> layer;  ///< by global id
  std::vector<std::string> layer_names, layer_materials;
  std::vector<Real> layer_density;
  std::vector<prep::SlopeWall> walls;
  std::string cross_section_text;
  double deposition_seconds = 0;
};

/// Packing fraction of the bulk: the fraction of the points of a square grid (spacing h) that
/// lie in a disk, over the points of the outline at least `margin` from its boundary.
Real bulk_packing_fraction(const std::vector<Vec2>& outline, const std::vector<Vec2>& x,
                           const std::vector<Real>& r, Real margin, Real h) {
  Vec2 lo = outline.front(), hi = lo;
  for (const Vec2& p : outline) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  Real r_max = 0;
  for (Real v : r) r_max = std::max(r_max, v);
  const Real cell = 2 * r_max;
  const auto nx = static_cast<std::int64_t>(std::ceil((hi.x() - lo.x()) / cell)) + 1;
  const auto ny = static_cast<std::int64_t>(std::ceil((hi.y() - lo.y()) / cell)) + 1;
  std::vector<std::vector<std::size_t>> cells(static_cast<std::size_t>(nx * ny));
  const auto cell_of = [&](const Vec2& p, std::int64_t& i, std::int64_t& j) {
    i = std::clamp<std::int64_t>(static_cast<std::int64_t>((p.x() - lo.x()) / cell), 0, nx - 1);
    j = std::clamp<std::int64_t>(static_cast<std::int64_t>((p.y() - lo.y()) / cell), 0, ny - 1);
  };
  for (std::size_t k = 0; k < x.size(); ++k) {
    std::int64_t i, j;
    cell_of(x[k], i, j);
    cells[static_cast<std::size_t>(j * nx + i)].push_back(k);
  }
  std::int64_t inside = 0, covered = 0;
  for (Real py = lo.y() + 0.5 * h; py < hi.y(); py += h)
    for (Real px = lo.x() + 0.5 * h; px < hi.x(); px += h) {
      const Vec2 p(px, py);
      if (!geology::polygon_covers(outline, p) || geology::distance_to_ring(outline, p) < margin)
        continue;
      ++inside;
      std::int64_t i, j;
      cell_of(p, i, j);
      bool in = false;
      for (std::int64_t b = std::max<std::int64_t>(j - 1, 0); b <= std::min(j + 1, ny - 1) && !in;
           ++b)
        for (std::int64_t a = std::max<std::int64_t>(i - 1, 0); a <= std::min(i + 1, nx - 1) && !in;
             ++a)
          for (std::size_t k : cells[static_cast<std::size_t>(b * nx + a)])
            if ((x[k] - p).squaredNorm() <= r[k] * r[k]) {
              in = true;
              break;
            }
      covered += in ? 1 : 0;
    }
  return inside > 0 ? static_cast<Real>(covered) / static_cast<Real>(inside) : 0.0;
}

class SlopePreparation final : public Protocol {
 public:
  SlopePreparation(const scenes::SceneSpec& scene, const SlopeSpec& spec, SlopeLayout layout,
                   contacts::LawTable final_laws)
      : spec_(spec),
        layout_(std::move(layout)),
        final_laws_(std::move(final_laws)),
        gravity_(scene.gravity),
        preparation_(spec.resolved_toml()) {
    double sum_d = 0;
    for (Real r : layout_.radii) sum_d += 2 * r;
    mean_d_ = sum_d / static_cast<double>(std::max<std::size_t>(layout_.radii.size(), 1));
    v_ref_ = std::sqrt(gravity_.norm() * mean_d_);
    quiet_.needed = spec_.static_steps;
    for (const std::string& m : layout_.layer_materials)
      layer_material_ids_.push_back(scenes::material_index(scene, m, spec.line, "slope.layers"));
  }

  std::string name() const override { return "slope"; }

  void start(solver::Simulation& sim) override {
    double m = 0;
    for (Index k = 0; k < sim.disks().n_local(); ++k) m += sim.disks().mass()[k];
    global_sum(sim, &m, 1);
    mass_ = m;
    std::ostringstream os;
    os << "deposited " << layout_.radii.size() << " disks in " << std::setprecision(3)
       << layout_.deposition_seconds << " s into the " << layout_.layer_names.size()
       << " layers of " << spec_.cross_section << "; settling under gravity ("
       << (spec_.wall_friction >= 0 ? "wall friction " + io::toml_real(spec_.wall_friction)
                                    : std::string("the laws' friction"))
       << ", no adhesion) until static (rms speed < " << spec_.static_velocity
       << " sqrt(g <d>) = " << spec_.static_velocity * v_ref_ << " m/s for " << spec_.static_steps
       << " steps)";
    log::info(os.str());
  }

  void before_step(solver::Simulation& sim) override {
    if (sim_laws_pending_) {  // a restart during the hold: the cemented slope's laws
      sim.set_laws(final_laws_);
      line_strengths(sim, wall_sums_.data());
      sim_laws_pending_ = false;
    }
    if (!holding_) damp_velocities(sim, spec_.damping);
  }

  bool after_step(solver::Simulation& sim) override {
    ++steps_;
    v_rms_ = rms_speed(sim);
    if (holding_) return hold_step(sim);
    // Wall reactions against the weight: at rest the walls carry it all.
    Vec2 reactions = Vec2::Zero();
    for (const bodies::Wall& w : sim.walls()) reactions += w.reaction();
    const Vec2 weight = mass_ * gravity_;
    balance_ = (reactions - weight).norm() / weight.norm();
    kinetic_ = sim.last_report().kinetic_energy / (mass_ * gravity_.norm() * mean_d_);
    const bool still = quiet_.observe(v_rms_ < spec_.static_velocity * v_ref_);
    if (steps_ >= spec_.min_steps && still) {
      finalize(sim);
      if (spec_.hold_steps == 0) return true;
      holding_ = true;  // the cemented slope, held with the scene's laws
      hold_start_ = steps_;
      std::ostringstream os;
      os << "holding the cemented slope with the scene's laws for " << spec_.hold_steps
         << " steps (stable: 99 % of the disks moving less than " << spec_.hold_displacement
         << " <d> = " << spec_.hold_displacement * mean_d_ << " m, at rest at the end)";
      log::info(os.str());
      return false;
    }
    if (steps_ >= spec_.max_steps) {
      std::ostringstream os;
      os << "the slope did not settle in " << steps_ << " steps (rms speed " << v_rms_ / v_ref_
         << " sqrt(g <d>), limit " << spec_.static_velocity
         << "): raise slope.settling.max_steps or static_velocity; no slope was written";
      throw RuntimeError(os.str());
    }
    return false;
  }

  std::vector<Observable> observables() const override {
    return {{"rms_speed", "m s-1", [this] { return v_rms_; }},
            {"kinetic_energy_ratio", "", [this] { return kinetic_; }},
            {"weight_balance", "", [this] { return balance_; }}};
  }

  std::string progress() const override {
    std::ostringstream os;
    if (holding_) {
      os << "hold  step " << steps_ - hold_start_ << "/" << spec_.hold_steps
         << "  largest displacement/<d> " << std::scientific << std::setprecision(2)
         << hold_max_ / mean_d_ << " (limit " << spec_.hold_displacement << ")  speed/sqrt(g<d>) "
         << v_rms_ / v_ref_;
      return os.str();
    }
    os << "settling  speed/sqrt(g<d>) " << std::scientific << std::setprecision(2)
       << v_rms_ / v_ref_ << " (limit " << spec_.static_velocity << ", quiet " << quiet_.count
       << "/" << quiet_.needed << ")  walls/weight-1 " << balance_;
    return os.str();
  }
  double fraction_done() const override { return -1; }

  void finish(solver::Simulation&, io::H5mdWriter& writer) override {
    if (!done_) return;
    writer.write_attributes(io::layout::summary_group("slope"),
                            {{"packing_fraction", slope_.packing_fraction},
                             {"coordination", slope_.coordination},
                             {"coordination_nonrattler", slope_.coordination_nonrattler},
                             {"settling_steps", static_cast<double>(slope_.settling_steps)},
                             {"interlayer_bonds", static_cast<double>(slope_.interlayer_bonds)},
                             {"wall_bonds", static_cast<double>(slope_.wall_bonds)},
                             {"weight_balance", balance_},
                             {"hold_max_displacement", hold_max_},
                             {"hold_p99_displacement", hold_p99_}},
                            {{"slope_file", spec_.file}});
  }

  std::optional<Summary> summary() const override {
    if (!done_) return std::nullopt;
    core::Json f = core::Json::object();
    f.set("completed", true);
    f.set("slope_file", spec_.file);
    f.set("cross_section", spec_.cross_section);
    f.set("disks", static_cast<std::int64_t>(slope_.radius.size()));
    f.set("deposition_seconds", slope_.deposition_seconds);
    f.set("settling_steps", slope_.settling_steps);
    f.set("settling_time", slope_.settling_time);
    f.set("packing_fraction_bulk", slope_.packing_fraction);
    f.set("packing_fraction_domain", domain_packing_);
    f.set("coordination", slope_.coordination);
    f.set("coordination_nonrattler", slope_.coordination_nonrattler);
    f.set("weight_balance", balance_);
    f.set("kinetic_energy_ratio", kinetic_);
    f.set("hold_steps", spec_.hold_steps);
    f.set("hold_max_displacement", hold_max_);
    f.set("hold_median_displacement", hold_median_);
    f.set("hold_p99_displacement", hold_p99_);
    f.set("hold_rms_speed", hold_steps_done_ > 0 ? core::Json(v_rms_) : core::Json());
    f.set("stable", hold_steps_done_ > 0 ? core::Json(stable_) : core::Json());
    core::Json layers = core::Json::array();
    for (std::size_t l = 0; l < slope_.layer_names.size(); ++l) {
      core::Json o = core::Json::object();
      o.set("name", slope_.layer_names[l]);
      o.set("material", slope_.layer_materials[l]);
      o.set("disks", slope_.layer_disks[l]);
      o.set("bonds", slope_.layer_bonds[l]);
      layers.push(std::move(o));
    }
    f.set("layers", std::move(layers));
    f.set("interlayer_contacts", slope_.interlayer_contacts);
    f.set("interlayer_bonds", slope_.interlayer_bonds);
    f.set("wall_bonds", slope_.wall_bonds);
    f.set("lines", lines_);
    return Summary{spec_.summary, std::move(f)};
  }

  std::string write_files(const RunFiles&, int rank) override {
    if (!done_ || rank != 0) return "";
    try {
      prep::write_slope(spec_.file, slope_);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }

  void checkpoint(core::Archive& ar) override {
    ar.tag("slope");
    ar(steps_, quiet_.count, v_rms_, balance_, kinetic_, done_, holding_, hold_start_, hold_max_);
    if (!holding_) return;
    // Held: what the bonding measured, and the scene's laws back in place on a restart.
    prep::PreparedSlope& s = slope_;
    ar(s.position, s.layer_bonds, s.interlayer_bonds, s.interlayer_contacts, s.wall_bonds,
       s.packing_fraction, s.coordination, s.coordination_nonrattler, s.settling_steps,
       s.settling_time, domain_packing_, wall_sums_);
    if (ar.loading()) {
      fill_layout();
      sim_laws_pending_ = true;
    }
  }

 private:
  /// One step of the hold: the largest displacement of a disk from where it was bonded.
  bool hold_step(solver::Simulation& sim) {
    const auto& d = sim.disks();
    double moved = 0;
    for (Index k = 0; k < d.n_local(); ++k)
      moved = std::max(
          moved,
          (d.position()[k] - slope_.position[static_cast<std::size_t>(d.global_id()[k])]).norm());
    if (sim.coupling()) sim.coupling()->max(&moved, 1);
    hold_max_ = std::max(hold_max_, moved);
    hold_steps_done_ = steps_ - hold_start_;
    if (hold_steps_done_ < spec_.hold_steps) return false;
    // The displacements since the bonds, gathered once: a loose disk on the free surface may
    // roll away without the slope moving, so the criterion is on the 99th percentile, with
    // the settling's speed limit at the end.
    std::vector<double> u(slope_.position.size(), 0.0);
    for (Index k = 0; k < d.n_local(); ++k) {
      const auto g = static_cast<std::size_t>(d.global_id()[k]);
      u[g] = (d.position()[k] - slope_.position[g]).norm();
    }
    global_sum(sim, u.data(), static_cast<int>(u.size()));
    std::sort(u.begin(), u.end());
    const auto at = [&](double q) {
      return u.empty() ? 0.0 : u[std::min(u.size() - 1, static_cast<std::size_t>(q * u.size()))];
    };
    hold_median_ = at(0.5);
    hold_p99_ = at(0.99);
    stable_ =
        hold_p99_ < spec_.hold_displacement * mean_d_ && v_rms_ < spec_.static_velocity * v_ref_;
    std::ostringstream os;
    os << "held " << hold_steps_done_ << " steps with the scene's laws: displacements since the "
       << "bonds median " << std::setprecision(3) << hold_median_ << " m, 99th percentile "
       << hold_p99_ << " m (" << hold_p99_ / mean_d_ << " <d>, limit " << spec_.hold_displacement
       << "), largest " << hold_max_ << " m; rms speed " << v_rms_ / v_ref_
       << " sqrt(g <d>) (limit " << spec_.static_velocity
       << "): " << (stable_ ? "stable" : "NOT stable");
    if (stable_)
      log::info(os.str());
    else
      log::global_warning(os.str() +
                          ": the cemented slope moves under its own weight with the "
                          "scene's laws (it would fail before any trigger)");
    done_ = true;
    return true;
  }

  /// What the slope file takes from the layout and the spec (not measured).
  void fill_layout() {
    prep::PreparedSlope& s = slope_;
    s.radius = layout_.radii;
    s.layer = layout_.layer;
    s.layer_names = layout_.layer_names;
    s.layer_materials = layout_.layer_materials;
    s.layer_density = layout_.layer_density;
    s.walls = layout_.walls;
    s.gravity = gravity_;
    s.cross_section = spec_.cross_section;
    s.cross_section_text = layout_.cross_section_text;
    s.layer_disks.assign(layout_.layer_names.size(), 0);
    for (std::int64_t l : layout_.layer) ++s.layer_disks[static_cast<std::size_t>(l)];
    s.deposition_seconds = layout_.deposition_seconds;
    s.preparation = preparation_;
    s.talus_version = talus::version_string();
  }

  /// Each wall line's strength from its bonds (thesis eq. 5.1-5.4, laws/line_strength.hpp):
  /// the measured sum of the bonded contacts' levers per unit length of line, with the law of
  /// the layers' disks with the line (when every layer has the same law with it).
  void line_strengths(const solver::Simulation& sim, const double* per_wall) {
    lines_ = core::Json::array();
    const auto& laws = sim.laws();
    for (std::size_t w = 0; w < layout_.walls.size(); ++w) {
      const prep::SlopeWall& wall = layout_.walls[w];
      Real length = 0;
      for (std::size_t k = 1; k < wall.points.size(); ++k)
        length += (wall.points[k] - wall.points[k - 1]).norm();
      const int wm = sim.walls()[w].material();
      const contacts::PairLaw* law = nullptr;
      bool uniform = true;
      for (int m : layer_material_ids_) {
        const contacts::PairLaw& l = laws.get(m, wm);
        if (law && (l.friction != law->friction || l.bond_strength != law->bond_strength))
          uniform = false;
        law = &l;
      }
      const double bonds = per_wall[2 * w], lever = per_wall[2 * w + 1] / length;
      core::Json o = core::Json::object();
      o.set("name", wall.name);
      o.set("role", wall.role);
      o.set("length", length);
      o.set("bonds", static_cast<std::int64_t>(bonds));
      o.set("lever_per_length", lever);
      std::ostringstream os;
      os << "line " << wall.name << " (" << wall.role << ", " << std::setprecision(4) << length
         << " m): " << static_cast<std::int64_t>(bonds) << " bonds, sum l / L = " << lever;
      if (law && uniform && law->friction > 0) {
        const laws::LineStrength st =
            laws::line_strength({law->friction, law->bond_strength},
                                lever > 0 ? lever : laws::kDenseLineLeverPerLength);
        if (lever > 0) {
          o.set("friction_angle_deg", st.friction_angle_deg);
          o.set("adhesion", st.adhesion);
          o.set("cohesion", st.cohesion);
          os << ": phi* " << st.friction_angle_deg << " deg, A* " << st.adhesion << " N/m^2, c "
             << st.cohesion << " N/m^2 (eq. 5.1-5.4)";
        } else {
          o.set("friction_angle_deg", st.friction_angle_deg);
          os << ": phi* " << st.friction_angle_deg << " deg, no cohesion";
        }
      }
      log::info(os.str());
      lines_.push(std::move(o));
    }
  }

  void finalize(solver::Simulation& sim) {
    // The cement: the scene's laws in place of the settling's, then the bonds.
    sim.set_laws(final_laws_);
    sim.create_bonds();
    const std::size_t n = layout_.radii.size(), n_layers = layout_.layer_names.size();
    // Gathered once: positions, force-carrying contacts per disk, bonds by layer pair.
    const std::size_t n_walls = layout_.walls.size();
    const std::size_t base = 3 * n, walls_at = base + n_layers + 4, nb = n_layers + 4 + 2 * n_walls;
    std::vector<double> buf(base + nb, 0.0);
    const auto& d = sim.disks();
    for (Index k = 0; k < d.n_local(); ++k) {
      const auto g = static_cast<std::size_t>(d.global_id()[k]);
      buf[2 * g] = d.position()[k].x();
      buf[2 * g + 1] = d.position()[k].y();
    }
    const auto& info = sim.contacts().info();
    const auto& solve = sim.contacts().solve();
    for (std::size_t k = 0; k < info.size(); ++k) {
      const auto& c = info[k];
      const bool bonded = c.bond == contacts::BondState::intact;
      if (c.wall >= 0) {
        buf[base + n_layers + 2] += bonded ? 1 : 0;
        if (bonded) {  // the line's bonds and their levers (eq. 5.2's sum)
          buf[walls_at + 2 * static_cast<std::size_t>(c.wall)] += 1;
          buf[walls_at + 2 * static_cast<std::size_t>(c.wall) + 1] += c.lever;
        }
        continue;
      }
      const auto a = static_cast<std::size_t>(c.key.a), b = static_cast<std::size_t>(c.key.b);
      if (solve[k].rn > 0) {
        buf[2 * n + a] += 1;
        buf[2 * n + b] += 1;
      }
      if (layout_.layer[a] == layout_.layer[b]) {
        buf[base + static_cast<std::size_t>(layout_.layer[a])] += bonded ? 1 : 0;
      } else {
        buf[base + n_layers] += bonded ? 1 : 0;
        buf[base + n_layers + 1] += solve[k].rn > 0 ? 1 : 0;
      }
    }
    global_sum(sim, buf.data(), static_cast<int>(buf.size()));
    std::vector<Vec2> x(n);
    double contacts2 = 0, contacts2_nr = 0, n_nr = 0, area = 0;
    for (std::size_t g = 0; g < n; ++g) {
      x[g] = Vec2(buf[2 * g], buf[2 * g + 1]);
      const double c = buf[2 * n + g];
      contacts2 += c;
      if (c >= 2) {
        contacts2_nr += c;
        n_nr += 1;
      }
      area += kPi * layout_.radii[g] * layout_.radii[g];
    }
    fill_layout();
    prep::PreparedSlope& s = slope_;
    s.position = x;
    Real d_max = 0, d_min = std::numeric_limits<Real>::infinity();
    for (Real r : layout_.radii) {
      d_max = std::max(d_max, 2 * r);
      d_min = std::min(d_min, 2 * r);
    }
    s.packing_fraction =
        bulk_packing_fraction(layout_.outline, x, layout_.radii, d_max, 0.25 * d_min);
    domain_packing_ = area / geology::polygon_area(layout_.outline);
    s.coordination = contacts2 / static_cast<double>(n);
    s.coordination_nonrattler = n_nr > 0 ? contacts2_nr / n_nr : 0.0;
    s.layer_bonds.assign(n_layers, 0);
    for (std::size_t l = 0; l < n_layers; ++l)
      s.layer_bonds[l] = static_cast<std::int64_t>(buf[base + l]);
    s.interlayer_bonds = static_cast<std::int64_t>(buf[base + n_layers]);
    s.interlayer_contacts = static_cast<std::int64_t>(buf[base + n_layers + 1]);
    s.wall_bonds = static_cast<std::int64_t>(buf[base + n_layers + 2]);
    s.settling_steps = steps_;
    s.settling_time = sim.time();
    wall_sums_.assign(buf.begin() + static_cast<std::ptrdiff_t>(walls_at), buf.end());
    line_strengths(sim, wall_sums_.data());
    done_ = spec_.hold_steps == 0;
    std::ostringstream os;
    os << "settled in " << steps_ << " steps (" << sim.time() << " s): packing fraction "
       << std::setprecision(4) << s.packing_fraction << " in the bulk (" << domain_packing_
       << " of the layers' area), coordination Z " << s.coordination << " ("
       << s.coordination_nonrattler
       << " without rattlers), walls/weight - 1 = " << std::setprecision(2) << balance_
       << "; bonds:";
    for (std::size_t l = 0; l < n_layers; ++l)
      os << " " << s.layer_names[l] << " " << s.layer_bonds[l];
    os << ", between layers " << s.interlayer_bonds << " (of " << s.interlayer_contacts
       << " contacts), with the walls " << s.wall_bonds;
    log::info(os.str());
  }

  SlopeSpec spec_;
  SlopeLayout layout_;
  contacts::LawTable final_laws_;
  Vec2 gravity_;
  std::string preparation_;
  Real mean_d_ = 1, v_ref_ = 1, mass_ = 0;
  std::int64_t steps_ = 0;
  QuietSteps quiet_;
  Real v_rms_ = 0, balance_ = 0, kinetic_ = 0, domain_packing_ = 0;
  bool done_ = false;
  bool holding_ = false;           ///< the bonds exist: the hold with the scene's laws
  bool sim_laws_pending_ = false;  ///< restarted during the hold: set the scene's laws
  bool stable_ = false;
  std::int64_t hold_start_ = 0, hold_steps_done_ = 0;
  Real hold_max_ = 0;                    ///< m: largest displacement of a disk since the bonds
  Real hold_median_ = 0, hold_p99_ = 0;  ///< m: at the end of the hold
  prep::PreparedSlope slope_;
  std::vector<int> layer_material_ids_;     ///< the layers' materials (material ids)
  std::vector<double> wall_sums_;           ///< per wall: bonds, sum of their levers (m)
  core::Json lines_ = core::Json::array();  ///< the lines' strengths (summary)
};

}  // namespace

std::string slope_product(const scenes::SceneSpec& scene) {
  const SlopeSpec* spec = scene.find_section<SlopeSpec>();
  return spec ? spec->file : "";
}

ProtocolRun make_slope(const scenes::SceneSpec& scene, int rank, int n_ranks) {
  const SlopeSpec* spec = scene.find_section<SlopeSpec>();
  TALUS_REQUIRE(spec, "make_slope without [slope]");
  const SlopeSpec& s = *spec;
  SlopeLayout L{
      geology::read_cross_section(s.cross_section_path), {}, {}, {}, {}, {}, {}, {}, {}, {}, 0};
  {
    std::ifstream in(s.cross_section_path, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    L.cross_section_text = os.str();
  }
  L.outline = L.section.layers_outline();
  const Real area = geology::polygon_area(L.outline);

  // Diameters: more than can fit (a disk of d_min each at packing 1); the deposition stops
  // when the domain is full. The seeded sequence's prefix does not depend on the count.
  scenes::DiskGeneratorSpec gen;
  gen.d_min = s.d_min;
  gen.d_max = s.d_max;
  gen.distribution = s.distribution;
  gen.seed = s.seed;
  const double cap = area / (0.25 * kPi * s.d_min * s.d_min) + 16;
  if (cap > 1e8)
    throw InputError({Diagnostic{scene.source_file, s.line, "slope.d_min",
                                 "the layers' area over a disk of d_min allows " +
                                     std::to_string(static_cast<std::int64_t>(cap)) +
                                     " disks (more than 1e8): raise d_min"}});
  gen.count = static_cast<std::int64_t>(cap);
  std::vector<Real> radii = scenes::sample_diameters(gen);
  for (Real& r : radii) r *= 0.5;

  prep::DepositionSpec dep;
  dep.polygon = L.outline;
  dep.until_full = true;
  dep.radii = radii;
  dep.seed = s.seed;
  const auto t0 = std::chrono::steady_clock::now();
  const prep::DepositionResult deposit = prep::deposit(dep);
  L.deposition_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  L.centres = deposit.centres;
  radii.resize(L.centres.size());
  L.radii = radii;
  if (L.centres.empty())
    throw InputError({Diagnostic{scene.source_file, s.line, "slope",
                                 "no disk of d_max fits into the layers of " + s.cross_section}});

  // Layers, materials, densities; each disk in the layer holding its centre (the nearest one
  // for a centre on no layer by round-off).
  const auto layers = L.section.layers();
  std::vector<int> layer_mat;
  for (const geology::Feature* f : layers) {
    L.layer_names.push_back(f->name);
    L.layer_materials.push_back(s.layer_materials.at(f->name));
    const int m = scenes::material_index(scene, L.layer_materials.back(), s.line, "slope.layers");
    layer_mat.push_back(m);
    L.layer_density.push_back(scene.materials[static_cast<std::size_t>(m)].density);
  }
  const std::size_t n = L.centres.size();
  L.layer.resize(n);
  std::vector<Real> density(n);
  std::vector<int> material(n);
  for (std::size_t k = 0; k < n; ++k) {
    int l = L.section.layer_at(L.centres[k]);
    if (l < 0) {
      Real best = std::numeric_limits<Real>::infinity();
      for (std::size_t j = 0; j < layers.size(); ++j) {
        const Real dist = geology::distance_to_ring(layers[j]->points, L.centres[k]);
        if (dist < best) {
          best = dist;
          l = static_cast<int>(j);
        }
      }
    }
    L.layer[k] = l;
    density[k] = L.layer_density[static_cast<std::size_t>(l)];
    material[k] = layer_mat[static_cast<std::size_t>(l)];
  }
  detail::SampleDisks sd = distribute_disks(L.centres, L.radii, density, material, rank, n_ranks);

  // The wall lines, fixed.
  std::vector<bodies::Wall> walls;
  for (const geology::Feature* f : L.section.walls()) {
    const std::string& m = s.wall_materials.at(f->name);
    const int mi = scenes::material_index(scene, m, s.line, "slope.walls");
    walls.push_back(detail::fixed_line_wall(f->name, f->points, mi));
    L.walls.push_back(
        prep::SlopeWall{f->name, std::string(geology::role_name(f->role)), m, f->points});
  }

  // Settling laws: the scene's without adhesion (no cement yet), the disk–wall friction
  // and rolling friction replaced when settling.wall_friction, wall_rolling_friction are given.
  contacts::LawTable final_laws = scenes::law_table(scene);
  contacts::LawTable settle = final_laws;
  std::set<int> wall_mats;
  for (const bodies::Wall& w : walls) wall_mats.insert(w.material());
  for (int a = 0; a < settle.n_materials(); ++a)
    for (int b = a; b < settle.n_materials(); ++b) {
      contacts::PairLaw law = settle.get(a, b);
      if (!law.defined) continue;
      law.bond_strength = 0;
      law.residual_adhesion = 0;
      const bool disk_wall = (wall_mats.count(a) != 0) != (wall_mats.count(b) != 0);
      if (disk_wall && spec->wall_friction >= 0) law.friction = spec->wall_friction;
      if (disk_wall && spec->wall_rolling_friction >= 0)
        law.rolling_friction = spec->wall_rolling_friction;
      settle.set(a, b, law);
    }

  solver::StepSettings step = scenes::step_settings(scene, sd.r_min);
  if (s.settle_dt > 0) step.dt = s.settle_dt;
  ProtocolRun run;
  run.plan.simulation = std::make_unique<solver::Simulation>(
      std::move(sd.disks), std::move(walls), std::move(settle), geometry::PeriodicBox{}, step,
      scenes::nlgs_settings(scene.solver));
  run.plan.n_steps = s.max_steps;
  run.plan.output = scene.output;
  run.plan.parallel = scene.parallel;
  fs::path settle_file = s.file;
  settle_file.replace_extension(".settle.h5");
  run.output_path = settle_file.string();
  run.protocol = std::make_unique<SlopePreparation>(scene, s, std::move(L), std::move(final_laws));
  return run;
}

}  // namespace talus::protocols
