#include "talus/protocols/preparation.hpp"

#include "protocol_util.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>

#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/io/h5md_writer.hpp"
#include "talus/io/run_layout.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/prep/deposition.hpp"
#include "talus/prep/membrane.hpp"
#include "talus/prep/sample_file.hpp"
#include "talus/protocols/operations.hpp"

namespace talus::protocols {

namespace fs = std::filesystem;

using detail::distribute_disks;
using detail::global_sum;
using detail::rms_speed;
using detail::SampleDisks;
using detail::segment_wall;

namespace {

Real density_of(const scenes::SceneSpec& spec, const std::string& material) {
  return spec
      .materials[scenes::material_index(spec, material, sample_spec(spec).line, "sample.material")]
      .density;
}

// ---- the preparation protocol
// ----------------------------------------------------------------------------

class Preparation final : public Protocol {
 public:
  Preparation(const scenes::SceneSpec& spec, std::vector<Real> radii, Real deposition_seconds,
              Real top)
      : spec_(sample_spec(spec)),
        radii_(std::move(radii)),
        density_(density_of(spec, spec_.material)),
        deposition_seconds_(deposition_seconds),
        top_(top),
        preparation_(sample_section_toml(spec_)) {
    v_ref_ = std::sqrt(spec_.relax_pressure / density_);
    quiet_.needed = spec_.static_steps;
  }

  std::string name() const override { return "preparation"; }

  void start(solver::Simulation& sim) override {
    pushed_ = sim.wall_index(spec_.periodic ? "top" : "right");
    std::ostringstream os;
    os << "deposited " << radii_.size() << " disks in " << std::setprecision(3)
       << deposition_seconds_ << " s (geometric deposition, top at " << top_
       << " m); relaxing frictionless under " << spec_.relax_pressure << " N/m on the "
       << (spec_.periodic ? "top" : "right") << " wall until static (speeds < "
       << spec_.static_velocity << " sqrt(p/rho) = " << spec_.static_velocity * v_ref_
       << " m/s for " << spec_.static_steps << " steps)";
    log::info(os.str());
  }

  /// Numerical damping of the relaxation: frictionless rattlers and the pushed wall would
  /// otherwise keep their speed without gravity; the relaxed state is what matters here.
  void before_step(solver::Simulation& sim) override { damp_velocities(sim, spec_.relax_damping); }

  bool after_step(solver::Simulation& sim) override {
    ++steps_;
    // The pushed wall: the right one (x), or the top one (y) of a periodic sample.
    const int axis = spec_.periodic ? 1 : 0;
    const bodies::Wall& pushed = sim.walls()[static_cast<std::size_t>(pushed_)];
    v_rms_ = rms_speed(sim);
    wall_speed_ = std::abs(pushed.velocity()[axis]);
    wall_x_ = (spec_.periodic ? top_ : spec_.width) + pushed.displacement()[axis];
    const Real limit = spec_.static_velocity * v_ref_;
    const bool still = quiet_.observe(v_rms_ < limit && wall_speed_ < limit);
    if (steps_ >= spec_.relax_min_steps && still) {
      finalize(sim);
      return true;
    }
    if (steps_ >= spec_.relax_max_steps) {
      std::ostringstream os;
      os << "the relaxation did not reach a static state in " << steps_ << " steps (rms speed "
         << v_rms_ / v_ref_ << " sqrt(p/rho), wall speed " << wall_speed_ / v_ref_
         << " sqrt(p/rho), limit " << spec_.static_velocity
         << "): raise sample.relaxation.max_steps or static_velocity; no sample was written";
      throw RuntimeError(os.str());
    }
    return false;
  }

  /// A disk on two of the membrane lists (the left and right walks met: the sample does not
  /// reach the top wall between the side walls) is refused before anything is written: the
  /// file would not load.
  void check_membranes_disjoint() const {
    const auto twice = prep::disk_on_two_lists(sample_);
    if (!twice) return;
    std::ostringstream os;
    os << "membranes: disk " << twice->disk << " is on the "
       << prep::kMembraneListNames[twice->first] << " and on the "
       << prep::kMembraneListNames[twice->second] << " after " << steps_
       << " relaxation steps: the walks along the two walls met (the sample does not fill the "
          "box up to the top wall); relax it longer (sample.relaxation.min_steps, "
          "static_velocity); no sample was written";
    throw RuntimeError(os.str());
  }

  std::vector<Observable> observables() const override {
    return {{"rms_speed", "m s-1", [this] { return v_rms_; }},
            {"wall_speed", "m s-1", [this] { return wall_speed_; }},
            {"wall_position", "m", [this] { return wall_x_; }}};
  }

  std::string progress() const override {
    std::ostringstream os;
    os << "relaxation  speeds/sqrt(p/rho) " << std::scientific << std::setprecision(2)
       << v_rms_ / v_ref_ << " (wall " << wall_speed_ / v_ref_ << ", limit "
       << spec_.static_velocity << ")";
    return os.str();
  }
  double fraction_done() const override { return -1; }

  void finish(solver::Simulation&, io::H5mdWriter& writer) override {
    if (!done_) return;
    writer.write_attributes(
        io::layout::summary_group("preparation"),
        {{"packing_fraction", sample_.packing_fraction},
         {"coordination", sample_.coordination},
         {"coordination_nonrattler", sample_.coordination_nonrattler},
         {"relaxation_steps", static_cast<double>(sample_.relaxation_steps)},
         {"membrane_left_disks", static_cast<double>(sample_.membrane_left.size())},
         {"membrane_right_disks", static_cast<double>(sample_.membrane_right.size())}},
        {{"sample_file", spec_.file}});
  }

  std::string write_files(const RunFiles&, int rank) override {
    if (!done_ || rank != 0) return "";
    try {
      prep::write_sample(spec_.file, sample_);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }

 private:
  void finalize(solver::Simulation& sim) {
    const auto& d = sim.disks();
    const std::size_t n = radii_.size();
    // Gather the whole sample (once, at the end) and count the force-carrying contacts.
    std::vector<double> buf(3 * n, 0.0);
    for (Index k = 0; k < d.n_local(); ++k) {
      const auto g = static_cast<std::size_t>(d.global_id()[k]);
      buf[2 * g] = d.position()[k].x();
      buf[2 * g + 1] = d.position()[k].y();
    }
    const auto& info = sim.contacts().info();
    const auto& solve = sim.contacts().solve();
    for (std::size_t k = 0; k < info.size(); ++k) {
      if (info[k].wall >= 0 || !(solve[k].rn > 0)) continue;
      buf[2 * n + static_cast<std::size_t>(info[k].key.a)] += 1;
      buf[2 * n + static_cast<std::size_t>(info[k].key.b)] += 1;
    }
    global_sum(sim, buf.data(), static_cast<int>(buf.size()));
    std::vector<Vec2> x(n);
    for (std::size_t g = 0; g < n; ++g) x[g] = Vec2(buf[2 * g], buf[2 * g + 1]);
    double contacts2 = 0, contacts2_nr = 0, n_nr = 0, area = 0;
    for (std::size_t g = 0; g < n; ++g) {
      const double c = buf[2 * n + g];
      contacts2 += c;
      if (c >= 2) {
        contacts2_nr += c;
        n_nr += 1;
      }
      area += kPi * radii_[g] * radii_[g];
    }
    const Real x_left = 0, x_right = spec_.periodic ? spec_.width : wall_x_, y_floor = 0;
    const Real y_top = spec_.periodic ? wall_x_ : top_;
    sample_.position = x;
    sample_.radius = radii_;
    sample_.material = spec_.material;
    sample_.density = density_;
    sample_.x_left = x_left;
    sample_.x_right = x_right;
    sample_.y_floor = y_floor;
    sample_.y_top = y_top;
    sample_.periodic = spec_.periodic;
    sample_.packing_fraction = area / ((x_right - x_left) * (y_top - y_floor));
    sample_.coordination = contacts2 / static_cast<double>(n);
    sample_.coordination_nonrattler = n_nr > 0 ? contacts2_nr / n_nr : 0.0;
    sample_.relaxation_steps = steps_;
    sample_.relaxation_time = sim.time();
    sample_.deposition_seconds = deposition_seconds_;
    sample_.preparation = preparation_;
    sample_.talus_version = talus::version_string();
    // The membranes: every rank finds the same chains from the same gathered sample.
    for (const prep::Side side : {prep::Side::left, prep::Side::right}) {
      if (spec_.periodic) break;  // no lateral walls, no membranes
      const std::vector<Index> chain =
          prep::boundary_chain(x, radii_, side, side == prep::Side::left ? x_left : x_right,
                               y_floor, top_, spec_.membrane_gap);
      auto& ids = side == prep::Side::left ? sample_.membrane_left : sample_.membrane_right;
      ids.assign(chain.begin(), chain.end());
      const std::vector<Index> loose = prep::loose_wall_disks(
          x, radii_, side, side == prep::Side::left ? x_left : x_right, spec_.membrane_gap, chain);
      auto& lids = side == prep::Side::left ? sample_.loose_left : sample_.loose_right;
      lids.assign(loose.begin(), loose.end());
    }
    check_membranes_disjoint();
    done_ = true;
    std::ostringstream os;
    os << "relaxed in " << steps_ << " steps (" << sim.time() << " s): packing fraction "
       << std::setprecision(4) << sample_.packing_fraction << ", coordination Z "
       << sample_.coordination << " (" << sample_.coordination_nonrattler << " without rattlers)";
    if (spec_.periodic)
      os << ", periodic (no membranes)";
    else
      os << ", membranes of " << sample_.membrane_left.size() << " and "
         << sample_.membrane_right.size() << " disks (+ " << sample_.loose_left.size() << " and "
         << sample_.loose_right.size() << " loose disks against the walls)";
    log::info(os.str());
  }

  void checkpoint(core::Archive& ar) override {
    ar.tag("preparation");
    ar(steps_, quiet_.count, v_rms_, wall_speed_, wall_x_, done_);
  }

  SampleSpec spec_;
  std::vector<Real> radii_;
  Real density_, deposition_seconds_, top_;
  std::string preparation_;
  Real v_ref_ = 1;
  std::int64_t steps_ = 0;
  QuietSteps quiet_;  // speeds below the limit
  int pushed_ = 0;    // the pushed wall: "right", or "top" of a periodic sample
  Real v_rms_ = 0, wall_speed_ = 0, wall_x_ = 0;
  bool done_ = false;
  prep::PreparedSample sample_;
};

}  // namespace

// ---- [sample] ----------------------------------------------------------------------------

std::shared_ptr<scenes::ProtocolSection> read_sample_section(io::SectionReader& r,
                                                             const scenes::SceneSpec& scene) {
  using io::closed;
  using io::gt;
  auto section = std::make_shared<SampleSection>();
  SampleSpec& v = section->sample;
  v.enabled = true;
  v.line = r.line();
  r.check_keys({"file", "material", "wall_material", "count", "d_min", "d_max", "distribution",
                "width", "periodic", "seed", "membrane_gap", "relaxation"});
  if (r.require("file") && r.string("file", v.file) && v.file.empty())
    r.error("file", "must not be empty");
  r.disk_material(v.material);
  if (r.require("wall_material")) r.material_name("wall_material", v.wall_material);
  if (r.require("count")) r.integer("count", v.count, closed(1, io::kMaxDisks));
  const bool has_min = r.require("d_min") && r.diameter("d_min", v.d_min);
  if (r.has("d_max")) {
    if (r.real("d_max", v.d_max, gt(0)) && has_min && v.d_max < v.d_min)
      r.error("d_max", "must be >= d_min = " + io::toml_real(v.d_min) + " (got " +
                           io::toml_real(v.d_max) + ")");
  } else {
    v.d_max = v.d_min;
  }
  r.choice("distribution", v.distribution, {"uniform_volume", "uniform"});
  if (r.require("width") && r.real("width", v.width, gt(0)) && v.d_max > 0 && v.width < 2 * v.d_max)
    r.error("width", "must hold at least two of the largest disks (>= 2 d_max = " +
                         io::toml_real(2 * v.d_max) + ", got " + io::toml_real(v.width) + ")");
  r.boolean("periodic", v.periodic);
  r.unsigned64("seed", v.seed);
  r.real("membrane_gap", v.membrane_gap, closed(0, 0.5));
  if (const auto rr = r.table("relaxation")) {
    rr->check_keys({"pressure", "wall_mass", "dt", "max_steps", "min_steps", "damping",
                    "static_velocity", "static_steps"});
    rr->real("pressure", v.relax_pressure, gt(0));
    rr->real("wall_mass", v.relax_wall_mass, io::ge(0));
    rr->real("dt", v.relax_dt, io::ge(0));
    rr->integer("max_steps", v.relax_max_steps, io::ge(1));
    rr->integer("min_steps", v.relax_min_steps, io::ge(0));
    rr->real("damping", v.relax_damping, io::Range{0.0, 1.0, false, true});
    rr->real("static_velocity", v.static_velocity, gt(0));
    rr->integer("static_steps", v.static_steps, io::ge(1));
  }
  // The sample is made by deposition: other disk sources and walls do not belong here.
  for (const char* k : {"disks", "generate", "disk_file", "walls", "loads", "periodic"}) {
    if (r.root_has(k))
      r.error_at_root(k, k,
                      "not allowed with [sample]: the prepared sample brings its disks and the "
                      "test its walls");
  }
  if (scene.gravity != Vec2::Zero() && r.root_has("gravity"))
    r.error_at_root("gravity", "gravity",
                    "must be [0, 0] with [sample]: the preparation and the tests run without "
                    "gravity (thesis chapter 3)");
  if (!v.material.empty() && !v.wall_material.empty())
    r.need_law(v.material, v.wall_material, "sample", "sample.wall_material");
  return section;
}

std::string SampleSection::resolved_toml() const {
  const std::string header = "[sample]\n";
  return header + "file = " + io::toml_string(sample.file) + "\n" +
         sample_section_toml(sample).substr(header.size());
}

const SampleSpec& sample_spec(const scenes::SceneSpec& scene) {
  static const SampleSpec none;
  const SampleSection* s = scene.find_section<SampleSection>();
  return s ? s->sample : none;
}

std::string sample_section_toml(const SampleSpec& v) {
  using io::toml_integer;
  using io::toml_real;
  using io::toml_string;
  std::ostringstream os;
  os << "[sample]\nmaterial = " << toml_string(v.material)
     << "\nwall_material = " << toml_string(v.wall_material)
     << "\ncount = " << toml_integer(v.count) << "\nd_min = " << toml_real(v.d_min)
     << "\nd_max = " << toml_real(v.d_max) << "\ndistribution = " << toml_string(v.distribution)
     << "\nwidth = " << toml_real(v.width) << "\nperiodic = " << io::toml_bool(v.periodic)
     << "\nseed = "
     << toml_integer(static_cast<std::int64_t>(  // as the reader's seeds: clamped to int64
            std::min<std::uint64_t>(v.seed, std::numeric_limits<std::int64_t>::max())))
     << "\nmembrane_gap = " << toml_real(v.membrane_gap)
     << "\n\n[sample.relaxation]\npressure = " << toml_real(v.relax_pressure)
     << "\nwall_mass = " << toml_real(v.relax_wall_mass) << "\ndt = " << toml_real(v.relax_dt)
     << "\nmax_steps = " << toml_integer(v.relax_max_steps)
     << "\nmin_steps = " << toml_integer(v.relax_min_steps)
     << "\ndamping = " << toml_real(v.relax_damping)
     << "\nstatic_velocity = " << toml_real(v.static_velocity)
     << "\nstatic_steps = " << toml_integer(v.static_steps) << "\n";
  return os.str();
}

std::string sample_product(const scenes::SceneSpec& scene) {
  return sample_spec(scene).file;
}

ProtocolRun make_preparation(const scenes::SceneSpec& spec, int rank, int n_ranks) {
  const SampleSpec& ss = sample_spec(spec);
  TALUS_REQUIRE(ss.enabled, "make_preparation without [sample]");
  scenes::DiskGeneratorSpec gen;
  gen.count = ss.count;
  gen.d_min = ss.d_min;
  gen.d_max = ss.d_max;
  gen.distribution = ss.distribution;
  gen.seed = ss.seed;
  std::vector<Real> radii = scenes::sample_diameters(gen);
  for (Real& r : radii) r *= 0.5;

  prep::DepositionSpec dep;
  dep.x_min = 0;
  dep.x_max = ss.width;
  dep.y_floor = 0;
  dep.periodic = ss.periodic;
  dep.radii = radii;
  dep.seed = ss.seed;
  const auto t0 = std::chrono::steady_clock::now();
  const prep::DepositionResult deposit = prep::deposit(dep);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const int mat = scenes::material_index(spec, ss.material, ss.line, "sample.material");
  const int wall_mat =
      scenes::material_index(spec, ss.wall_material, ss.line, "sample.wall_material");
  const Real density = spec.materials[mat].density;
  SampleDisks sd = distribute_disks(deposit.centres, radii, density, mat, rank, n_ranks);
  bodies::DiskStore& disks = sd.disks;
  const Real area = sd.area, mean_d = sd.mean_d, r_min = sd.r_min;
  const Real top = deposit.top, w = ss.width;
  bodies::AxisDrive push;
  push.kind = bodies::AxisDrive::Kind::force;
  std::vector<bodies::Wall> walls;
  geometry::PeriodicBox box;
  if (ss.periodic) {
    // Periodic along x: a floor and a top line; the top is pushed down by p W. Default mass:
    // one layer of disks along it.
    box = geometry::PeriodicBox(0, w);
    const Real wall_mass =
        ss.relax_wall_mass > 0 ? ss.relax_wall_mass : density * area * mean_d / top;
    push.value = -ss.relax_pressure * w;
    walls.emplace_back("floor", bodies::Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)},
                       Vec2(0, 1), wall_mat, bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
    walls.emplace_back("top", bodies::Wall::Shape::line, std::vector<Vec2>{Vec2(0, top)},
                       Vec2(0, -1), wall_mat, bodies::AxisDrive{}, push, wall_mass);
  } else {
    // Default wall mass: one column of disks along the wall.
    const Real wall_mass =
        ss.relax_wall_mass > 0 ? ss.relax_wall_mass : density * area * mean_d / w;
    push.value = -ss.relax_pressure * top;
    walls.push_back(segment_wall("floor", -0.5 * w, 1.5 * w, 0, wall_mat));
    walls.emplace_back("left", bodies::Wall::Shape::segment,
                       std::vector<Vec2>{Vec2(0, 0), Vec2(0, top)}, Vec2(1, 0), wall_mat,
                       bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
    walls.emplace_back("right", bodies::Wall::Shape::segment,
                       std::vector<Vec2>{Vec2(w, 0), Vec2(w, top)}, Vec2(-1, 0), wall_mat, push,
                       bodies::AxisDrive{}, wall_mass);
    walls.push_back(segment_wall("top", 1.5 * w, -0.5 * w, top, wall_mat));
  }

  // Frictionless, cohesionless relaxation whatever the test's laws.
  contacts::LawTable laws(static_cast<int>(spec.materials.size()));
  contacts::PairLaw smooth;
  laws.set(mat, mat, smooth);
  laws.set(mat, wall_mat, smooth);

  solver::StepSettings step = scenes::step_settings(spec, r_min);
  if (ss.relax_dt > 0) step.dt = ss.relax_dt;
  ProtocolRun run;
  run.plan.simulation =
      std::make_unique<solver::Simulation>(std::move(disks), std::move(walls), std::move(laws), box,
                                           step, scenes::nlgs_settings(spec.solver));
  run.plan.n_steps = ss.relax_max_steps;
  run.plan.output = spec.output;
  run.plan.parallel = spec.parallel;
  fs::path relax = ss.file;
  relax.replace_extension(".relax.h5");
  run.output_path = relax.string();
  run.protocol = std::make_unique<Preparation>(spec, radii, seconds, top);
  return run;
}

}  // namespace talus::protocols
