#include "talus/protocols/landslide.hpp"

#include "protocol_util.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>

#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/geometry/disk_segment.hpp"
#include "talus/io/h5md_writer.hpp"
#include "talus/io/number_table.hpp"
#include "talus/io/run_layout.hpp"
#include "talus/prep/slope_file.hpp"
#include "talus/protocols/operations.hpp"
#include "talus/protocols/slope.hpp"

namespace talus::protocols {

namespace fs = std::filesystem;
using detail::global_sum;

// ---- the [landslide] section ----------------------------------------------------------------

Real LandslideSpec::level_at(Real t) const {
  if (t <= water_time.front()) return water_level.front();
  for (std::size_t k = 1; k < water_time.size(); ++k)
    if (t < water_time[k])
      return water_level[k - 1] + (water_level[k] - water_level[k - 1]) * (t - water_time[k - 1]) /
                                      (water_time[k] - water_time[k - 1]);
  return water_level.back();
}

Vec2 LandslideSpec::base_acceleration(Real t) const {
  const Earthquake& q = earthquake;
  if (!q.on || q.time.empty()) return Vec2::Zero();
  const Real u = t - q.start;
  if (u < q.time.front() || u > q.time.back()) return Vec2::Zero();
  std::size_t k = 1;
  while (k + 1 < q.time.size() && u > q.time[k]) ++k;
  const Real w = q.time[k] > q.time[k - 1] ? (u - q.time[k - 1]) / (q.time[k] - q.time[k - 1]) : 0;
  return q.scale *
         Vec2(q.ax[k - 1] + w * (q.ax[k] - q.ax[k - 1]), q.ay[k - 1] + w * (q.ay[k] - q.ay[k - 1]));
}

bool LandslideSpec::Erosion::window(Real t, Vec2& lo, Vec2& hi) const {
  if (!on || time.empty() || t < time.front()) return false;
  std::size_t k = 1;
  while (k < time.size() && t >= time[k]) ++k;
  const auto at = [&](const std::vector<Real>& v) {
    if (k >= time.size()) return v.back();
    const Real w = (t - time[k - 1]) / (time[k] - time[k - 1]);
    return v[k - 1] + w * (v[k] - v[k - 1]);
  };
  lo = Vec2(at(x_min), at(y_min));
  hi = Vec2(at(x_max), at(y_max));
  return true;
}

namespace {

/// [landslide.erosion]: the window's table.
void read_erosion(io::SectionReader& t, LandslideSpec::Erosion& e) {
  t.check_keys({"time", "x_min", "x_max", "y_min", "y_max", "every"});
  e.on = true;
  t.integer("every", e.every, io::ge(1));
  std::vector<Real>* columns[] = {&e.time, &e.x_min, &e.x_max, &e.y_min, &e.y_max};
  const char* names[] = {"time", "x_min", "x_max", "y_min", "y_max"};
  bool ok = true;
  for (int c = 0; c < 5; ++c)
    ok = t.require(names[c]) &&
         t.numbers(names[c], 0, *columns[c],
                   c == 0 ? "an array of times (s)" : "an array of coordinates (m)") &&
         ok;
  if (!ok) return;
  for (int c = 1; c < 5; ++c)
    if (columns[c]->size() != e.time.size()) {
      t.error(names[c], "has " + std::to_string(columns[c]->size()) + " values for " +
                            std::to_string(e.time.size()) + " times");
      ok = false;
    }
  if (!ok) return;
  for (std::size_t k = 1; k < e.time.size(); ++k)
    if (!(e.time[k] > e.time[k - 1])) {
      t.error("time", "must increase strictly (element " + std::to_string(k) + ")");
      return;
    }
  for (std::size_t k = 0; k < e.time.size(); ++k)
    if (!(e.x_max[k] > e.x_min[k]) || !(e.y_max[k] > e.y_min[k])) {
      t.error("x_max", "the window of row " + std::to_string(k + 1) +
                           " is empty: x_max > x_min and y_max > y_min are needed");
      return;
    }
}

/// [landslide.earthquake]: a record from a file (t, a_x, a_y per line) or inline arrays.
void read_earthquake(io::SectionReader& t, const scenes::SceneSpec& scene,
                     LandslideSpec::Earthquake& q) {
  t.check_keys({"file", "time", "acceleration_x", "acceleration_y", "scale", "start"});
  q.on = true;
  t.real("scale", q.scale);
  t.real("start", q.start);
  const bool inline_record = t.has("time") || t.has("acceleration_x") || t.has("acceleration_y");
  if (t.has("file") == inline_record) {
    t.error_here(
        "give the record either as file = \"<t, a_x, a_y per line>\" or as the arrays time, "
        "acceleration_x, acceleration_y");
    return;
  }
  std::vector<Real> time, ax, ay;
  if (t.has("file")) {
    if (!t.string("file", q.file)) return;
    fs::path path(q.file);
    if (path.is_relative()) path = fs::path(scene.source_file).parent_path() / path;
    try {
      io::NumberTable table = io::read_number_table(path.lexically_normal().string(), 3, q.file);
      time = table.columns[0];
      ax = table.columns[1];
      ay = table.columns[2];
    } catch (const InputError& e) {
      for (const Diagnostic& d : e.diagnostics()) t.error("file", d.format());
      return;
    }
  } else {
    bool ok = t.require("time") && t.numbers("time", 0, time, "an array of times (s)");
    ok = t.require("acceleration_x") &&
         t.numbers("acceleration_x", 0, ax, "an array of accelerations (m/s^2)") && ok;
    ok = t.require("acceleration_y") &&
         t.numbers("acceleration_y", 0, ay, "an array of accelerations (m/s^2)") && ok;
    if (!ok) return;
    if (ax.size() != time.size() || ay.size() != time.size()) {
      t.error("time", "has " + std::to_string(time.size()) + " times for " +
                          std::to_string(ax.size()) + " and " + std::to_string(ay.size()) +
                          " accelerations");
      return;
    }
  }
  const std::string key = q.file.empty() ? "time" : "file";
  if (time.size() < 2) {
    t.error(key, "the record needs at least two samples");
    return;
  }
  for (std::size_t k = 1; k < time.size(); ++k)
    if (!(time[k] > time[k - 1])) {
      t.error(key, "the record's times must increase strictly (sample " + std::to_string(k + 1) +
                       ": " + io::toml_real(time[k]) + " s after " + io::toml_real(time[k - 1]) +
                       " s)");
      return;
    }
  q.time = std::move(time);
  q.ax = std::move(ax);
  q.ay = std::move(ay);
}

}  // namespace

std::shared_ptr<scenes::ProtocolSection> read_landslide_section(io::SectionReader& r,
                                                                const scenes::SceneSpec& scene) {
  using io::ge;
  using io::gt;
  auto spec = std::make_shared<LandslideSpec>();
  LandslideSpec& v = *spec;
  r.check_keys({"water_time", "water_level", "unit_weight", "weakening_distance",
                "weakened_friction", "weakening", "weakening_start", "weakening_levels",
                "failure_velocity", "failure_displacement", "avalanche_tolerance", "rest_steps",
                "summary", "earthquake", "erosion"});
  if (!r.root_has("slope"))
    r.error_here(
        "needs the [slope] section that made the prepared slope (the run starts from "
        "its file)");
  if (scene.solver.steps == 0 && !(scene.solver.duration > 0))
    r.error_here("needs solver.duration (or solver.steps): the landslide runs for a set time");
  const bool has_t = r.has("water_time"), has_h = r.has("water_level");
  if (has_t != has_h) r.error_here("give both water_time and water_level, or neither");
  if (has_t && has_h) {
    std::vector<Real> t, h;
    const bool ok_t = r.numbers("water_time", 0, t, "an array of times (s)");
    const bool ok_h = r.numbers("water_level", 0, h, "an array of water levels (m)");
    if (ok_t && ok_h) {
      bool fine = true;
      if (t.size() != h.size()) {
        r.error("water_level", "has " + std::to_string(h.size()) + " levels for " +
                                   std::to_string(t.size()) + " times");
        fine = false;
      }
      for (std::size_t k = 1; k < t.size(); ++k)
        if (!(t[k] > t[k - 1])) {
          r.error("water_time", "must increase strictly (element " + std::to_string(k) + ")");
          fine = false;
          break;
        }
      if (fine) {
        v.water_time = t;
        v.water_level = h;
      }
    }
  }
  r.real("unit_weight", v.unit_weight, ge(0));
  r.real("weakening_distance", v.weakening_distance, gt(0));
  r.real("weakened_friction", v.weakened_friction, ge(0));
  r.choice("weakening", v.weakening, {"step", "linear"});
  if (v.weakening == "step") {
    for (const char* k : {"weakening_start", "weakening_levels"})
      if (r.has(k)) r.error(k, "only with weakening = \"linear\"");
  } else {
    r.real("weakening_start", v.weakening_start, ge(0));
    r.integer("weakening_levels", v.weakening_levels, io::closed(2, 1000));
    if (!(v.weakening_start < v.weakening_distance))
      r.error("weakening_start", "must be below weakening_distance (D_c = " +
                                     io::toml_real(v.weakening_distance) + " m)");
  }
  if (auto t = r.table("earthquake")) read_earthquake(*t, scene, v.earthquake);
  if (auto t = r.table("erosion")) read_erosion(*t, v.erosion);
  r.real("failure_velocity", v.failure_velocity, gt(0));
  r.real("failure_displacement", v.failure_displacement, ge(0));
  r.real("avalanche_tolerance", v.avalanche_tolerance, ge(0));
  r.integer("rest_steps", v.rest_steps, ge(0));
  r.string("summary", v.summary);
  return spec;
}

std::string LandslideSpec::resolved_toml() const {
  using io::toml_real;
  std::ostringstream os;
  const auto list = [&](const std::vector<Real>& xs) {
    std::string s = "[";
    for (std::size_t k = 0; k < xs.size(); ++k) s += (k ? ", " : "") + toml_real(xs[k]);
    return s + "]";
  };
  os << "[landslide]\nwater_time = " << list(water_time) << "\nwater_level = " << list(water_level)
     << "\nunit_weight = " << toml_real(unit_weight)
     << "\nweakening_distance = " << toml_real(weakening_distance)
     << "\nweakened_friction = " << toml_real(weakened_friction)
     << "\nweakening = " << io::toml_string(weakening);
  if (weakening == "linear")
    os << "\nweakening_start = " << toml_real(weakening_start)
       << "\nweakening_levels = " << io::toml_integer(weakening_levels);
  os << "\nfailure_velocity = " << toml_real(failure_velocity)
     << "\nfailure_displacement = " << toml_real(failure_displacement)
     << "\navalanche_tolerance = " << toml_real(avalanche_tolerance)
     << "\nrest_steps = " << io::toml_integer(rest_steps)
     << "\nsummary = " << io::toml_string(summary) << "\n";
  if (earthquake.on) {
    const Earthquake& q = earthquake;
    os << "\n[landslide.earthquake]\n";
    if (!q.file.empty()) os << "# the record of " << io::toml_string(q.file) << "\n";
    os << "time = " << list(q.time) << "\nacceleration_x = " << list(q.ax)
       << "\nacceleration_y = " << list(q.ay) << "\nscale = " << toml_real(q.scale)
       << "\nstart = " << toml_real(q.start) << "\n";
  }
  if (erosion.on) {
    const Erosion& e = erosion;
    os << "\n[landslide.erosion]\ntime = " << list(e.time) << "\nx_min = " << list(e.x_min)
       << "\nx_max = " << list(e.x_max) << "\ny_min = " << list(e.y_min)
       << "\ny_max = " << list(e.y_max) << "\nevery = " << io::toml_integer(e.every) << "\n";
  }
  return os.str();
}

// ---- the run ---------------------------------------------------------------------------------

namespace {

/// A wall line's frame: t from its first point to its last, n its normal on the mass's side.
struct LineFrame {
  int wall = -1;
  Vec2 a = Vec2::Zero(), t = Vec2::UnitX(), n = Vec2::UnitY();
};

LineFrame line_frame(const prep::SlopeWall& w, int index, const Vec2& mass_centre) {
  LineFrame f;
  f.wall = index;
  f.a = w.points.front();
  f.t = (w.points.back() - w.points.front()).normalized();
  f.n = Vec2(-f.t.y(), f.t.x());
  if ((mass_centre - f.a).dot(f.n) < 0) f.n = -f.n;
  return f;
}

/// The weakening's materials: each layer material has `levels` twins, twin j (1..levels) with
/// the friction with SR lowered by j / levels of the drop; `levels` is 1 for the step law.
struct WeakeningTable {
  int levels = 1;
  std::vector<int> base;               ///< material -> its layer material (itself if not a twin)
  std::vector<int> level;              ///< material -> its level (0: not weakened)
  std::vector<std::vector<int>> twin;  ///< twin[base][j]: the material (twin[base][0] = base)
  bool weakens(int m) const { return m < static_cast<int>(twin.size()) && !twin[m].empty(); }
  bool full(int m) const { return level[static_cast<std::size_t>(m)] == levels; }
};

class Landslide final : public Protocol {
 public:
  Landslide(const LandslideSpec& spec, prep::PreparedSlope slope, WeakeningTable weak,
            std::vector<LineFrame> lines, const Vec2& gravity)
      : spec_(spec),
        slope_(std::move(slope)),
        weak_(std::move(weak)),
        lines_(std::move(lines)),
        gravity_(gravity) {
    double sum_d = 0;
    for (Real r : slope_.radius) sum_d += 2 * r;
    mean_d_ = sum_d / static_cast<double>(std::max<std::size_t>(slope_.radius.size(), 1));
    v_ref_ = std::sqrt(gravity_.norm() * mean_d_);
    const LineFrame& sr = lines_[0];
    cos_dip_ = std::abs(sr.t.x());
  }

  std::string name() const override { return "landslide"; }
  /// The run's step cap: a summary after it (or after the deposit) is of a completed run.
  void set_planned_steps(std::int64_t n) { planned_steps_ = n; }

  void start(solver::Simulation& sim) override {
    double bonds = static_cast<double>(sim.create_bonds());
    global_sum(sim, &bonds, 1);
    std::int64_t in_file = slope_.interlayer_bonds + slope_.wall_bonds;
    for (std::int64_t b : slope_.layer_bonds) in_file += b;
    std::ostringstream os;
    os << "landslide on " << slope_.radius.size() << " disks: " << static_cast<std::int64_t>(bonds)
       << " cement bonds (the slope file's " << in_file << "); water table parallel to "
       << slope_.walls[static_cast<std::size_t>(lines_[0].wall)].name << " from "
       << spec_.water_level.front() << " to " << spec_.water_level.back()
       << " m; weakening beyond D_c = " << spec_.weakening_distance << " m";
    log::info(os.str());
    if (static_cast<std::int64_t>(bonds) != in_file)
      log::global_warning("landslide: the bonds made again (" +
                          std::to_string(static_cast<std::int64_t>(bonds)) +
                          ") differ from the slope file's (" + std::to_string(in_file) + ")");
    measure(sim);
    front0_ = front_;
  }

  void before_step(solver::Simulation& sim) override {
    // The coming step's water table, base acceleration and buoyancies; the disks' weakening
    // levels from their displacements (never back).
    erode(sim);
    // After the failure, the avalanche's tolerance (set here, so that a restart past the
    // failure has it too).
    if (fail_time_ >= 0 && spec_.avalanche_tolerance > 0 &&
        sim.nlgs_settings().tolerance != spec_.avalanche_tolerance)
      sim.set_solver_tolerance(spec_.avalanche_tolerance);
    const Real t = sim.time() + sim.step_settings().dt;
    level_ = spec_.level_at(t);
    base_acc_ = spec_.base_acceleration(t);
    const LineFrame& sr = lines_[0];
    auto& d = sim.disks();
    auto& mat = d.material();
    local_u_ = 0;
    local_submerged_ = 0;
    const Real dc = spec_.weakening_distance, d1 = spec_.weakening_start;
    const bool linear = spec_.weakening == "linear";
    for (Index k = 0; k < d.n_local(); ++k) {
      const int m = mat[k];
      const int b = weak_.base[static_cast<std::size_t>(m)];
      if (weak_.weakens(b)) {
        const Real slip = slip_of(d, static_cast<std::size_t>(k));
        int target = 0;
        if (slip > dc)
          target = weak_.levels;
        else if (linear && slip > d1)
          target =
              std::min(weak_.levels - 1,
                       static_cast<int>(std::floor((slip - d1) / (dc - d1) * weak_.levels + 0.5)));
        const int now = weak_.level[static_cast<std::size_t>(m)];
        if (target > now) mat[k] = weak_.twin[static_cast<std::size_t>(b)][target];
      }
      Vec2 f = -d.mass()[k] * base_acc_;
      if (!weak_.full(mat[k]) && spec_.unit_weight > 0) {
        const Real area = area_under_water(d.position()[k], d.radius()[k]);
        if (area > 0) {
          const Vec2 fp = area * spec_.unit_weight * cos_dip_ * sr.n;
          f += fp;
          local_u_ += fp.norm();
          local_submerged_ += 1;
        }
      }
      d.external_force()[k] = f;
    }
  }

  std::vector<DiskField> disk_fields() const override {
    std::vector<DiskField> f{{"slip", "m"}, {"submerged", ""}, {"weakened", ""}};
    if (spec_.erosion.on) f.push_back({"eroded", ""});
    return f;
  }

  /// Per disk, the owned ones then the removed ones (their state at removal).
  std::vector<std::vector<double>> disk_field_values(const solver::Simulation& sim) const override {
    const auto& owned = sim.disks();
    const auto& gone = sim.removed_disks();
    const auto n_owned = static_cast<std::size_t>(owned.n_local());
    const std::size_t n = n_owned + static_cast<std::size_t>(gone.n_local());
    std::vector<std::vector<double>> v(disk_fields().size(), std::vector<double>(n, 0.0));
    for (std::size_t k = 0; k < n; ++k) {
      const bool removed = k >= n_owned;
      const bodies::DiskStore& d = removed ? gone : owned;
      const std::size_t i = removed ? k - n_owned : k;
      const Vec2& x = d.position()[i];
      const Real r = d.radius()[i];
      v[0][k] = slip_of(d, i);
      v[1][k] = removed ? 0.0 : area_under_water(x, r) / (kPi * r * r);
      v[2][k] = static_cast<double>(weak_.level[static_cast<std::size_t>(d.material()[i])]) /
                weak_.levels;
      if (spec_.erosion.on) v[3][k] = removed ? 1.0 : 0.0;
    }
    return v;
  }

  bool after_step(solver::Simulation& sim) override {
    last_step_ = sim.step_index();
    measure(sim);
    if (!(mass_ > 0)) {
      std::ostringstream os;
      os << "no disk is left at t = " << sim.time() << " s (the erosion removed all "
         << static_cast<std::int64_t>(eroded_[0]) << "): the run ends";
      log::info(os.str());
      ended_ = true;
      return true;
    }
    // Failure: the mass's mean speed above the limit for kFailureSteps steps in a row or more
    // (a few loose disks, or the first step's settling of the contacts, are not a failure),
    // and within that streak its mean displacement past failure_displacement <d> (a local
    // collapse that comes to rest is not one either); dated at the first step of the streak.
    if (fail_time_ < 0) {
      const Real v_lim = spec_.failure_velocity * v_ref_;
      const bool moving = v_mean_ > v_lim;
      if (moving && moving_.count == 0) {
        streak_time_ = sim.time();
        streak_level_ = level_;
      }
      const bool was_streak = moving_.count >= moving_.needed;
      const bool streak = moving_.observe(moving);
      if (streak && mean_slip_ > spec_.failure_displacement * mean_d_) {
        fail_time_ = streak_time_;
        fail_level_ = streak_level_;
        std::ostringstream os;
        os << "the slope fails at t = " << fail_time_ << " s, water level " << fail_level_
           << " m (mean speed above " << v_lim << " m/s from then on, for " << moving_.count
           << " steps so far; mean displacement " << mean_slip_ << " m > "
           << spec_.failure_displacement * mean_d_ << " m)";
        log::info(os.str());
        if (spec_.avalanche_tolerance > 0) {
          std::ostringstream ts;
          ts << "from the next step on the solve's tolerance is " << spec_.avalanche_tolerance
             << " (landslide.avalanche_tolerance)";
          log::info(ts.str());
        }
      } else if (was_streak && !moving) {
        std::ostringstream os;
        os << "motion from t = " << streak_time_ << " s (water level " << streak_level_
           << " m) stopped at t = " << sim.time() << " s with a mean displacement of " << mean_slip_
           << " m (<= " << spec_.failure_displacement * mean_d_ << " m): not a failure";
        log::info(os.str());
      }
    }
    peak_max_ = std::max(peak_max_, v_max_);
    peak_mean_ = std::max(peak_mean_, v_mean_);
    // After the failure, the deposit: the mean speed back below the limit for rest_steps
    // steps in a row ends the run (rest_steps 0: it runs for solver.duration).
    if (fail_time_ >= 0 && deposit_time_ < 0 && spec_.rest_steps > 0 && sim.time() > fail_time_) {
      resting_.needed = spec_.rest_steps;
      if (resting_.observe(v_mean_ < spec_.failure_velocity * v_ref_)) {
        deposit_time_ = sim.time();
        std::ostringstream os;
        os << "the mass is at rest at t = " << deposit_time_ << " s (mean speed below "
           << spec_.failure_velocity * v_ref_ << " m/s for " << spec_.rest_steps
           << " steps): the deposit; front at " << front_ << " m (run-out " << front_ - front0_
           << " m)";
        log::info(os.str());
        return true;
      }
    }
    return false;
  }

  std::vector<Observable> observables() const override {
    std::vector<Observable> obs{
        {"water_level", "m", [this] { return level_; }},
        {"U_SR", "N m-1", [this] { return u_sr_; }},
        {"N_eff_SR", "N m-1", [this] { return forces_[0][0]; }},
        {"T_SR", "N m-1", [this] { return forces_[0][1]; }},
        {"N_SR", "N m-1", [this] { return forces_[0][0] + u_sr_; }},
        {"mobilised_SR", "",
         [this] { return forces_[0][0] > 0 ? forces_[0][1] / forces_[0][0] : 0.0; }},
        {"N_eff_BF", "N m-1", [this] { return forces_[1][0]; }},
        {"T_BF", "N m-1", [this] { return forces_[1][1]; }},
        {"N_eff_SS", "N m-1", [this] { return forces_[2][0]; }},
        {"T_SS", "N m-1", [this] { return forces_[2][1]; }},
        {"v_max", "m s-1", [this] { return v_max_; }},
        {"v_mean", "m s-1", [this] { return v_mean_; }},
        {"v_front", "m s-1", [this] { return v_front_; }},
        {"mean_slip", "m", [this] { return mean_slip_; }},
        {"front_x", "m", [this] { return front_; }},
        {"centre_x", "m", [this] { return centre_.x(); }},
        {"centre_y", "m", [this] { return centre_.y(); }},
        {"weakened_disks", "", [this] { return weakened_; }},
        {"submerged_disks", "", [this] { return submerged_; }}};
    if (spec_.erosion.on) {
      obs.push_back({"eroded_disks", "", [this] { return eroded_[0]; }});
      obs.push_back({"eroded_mass", "kg m-1", [this] { return eroded_[1]; }});
      obs.push_back({"eroded_step_disks", "", [this] { return eroded_step_[0]; }});
      obs.push_back({"eroded_step_mass", "kg m-1", [this] { return eroded_step_[1]; }});
    }
    if (spec_.earthquake.on) {
      obs.push_back({"base_ax", "m s-2", [this] { return base_acc_.x(); }});
      obs.push_back({"base_ay", "m s-2", [this] { return base_acc_.y(); }});
    }
    return obs;
  }

  std::string progress() const override {
    std::ostringstream os;
    os << std::setprecision(3) << "h_w " << level_ << " m  U_SR " << u_sr_ << "  T/N'_SR "
       << (forces_[0][0] > 0 ? forces_[0][1] / forces_[0][0] : 0.0) << "  v_max " << v_max_
       << " m/s  front " << front_ << " m  weakened " << weakened_;
    return os.str();
  }
  double fraction_done() const override { return -1; }

  void finish(solver::Simulation&, io::H5mdWriter& writer) override {
    writer.write_attributes(io::layout::summary_group("landslide"),
                            {{"failure_time", fail_time_},
                             {"failure_water_level", fail_level_},
                             {"peak_max_speed", peak_max_},
                             {"peak_mean_speed", peak_mean_},
                             {"run_out", front_ - front0_},
                             {"deposit_time", deposit_time_}},
                            {});
  }

  std::optional<Summary> summary() const override {
    core::Json f = core::Json::object();
    // Completed: at the deposit, with no disk left or at the run's last step (a run stopped
    // by a signal is not).
    f.set("completed",
          ended_ || deposit_time_ >= 0 || (planned_steps_ > 0 && last_step_ >= planned_steps_));
    f.set("disks", static_cast<std::int64_t>(slope_.radius.size()));
    f.set("failed", fail_time_ >= 0);
    f.set("failure_time", fail_time_ >= 0 ? core::Json(fail_time_) : core::Json());
    f.set("failure_water_level", fail_time_ >= 0 ? core::Json(fail_level_) : core::Json());
    f.set("peak_max_speed", peak_max_);
    f.set("peak_mean_speed", peak_mean_);
    f.set("front_start", front0_);
    f.set("front_end", front_);
    f.set("run_out", front_ - front0_);
    f.set("weakened_disks", weakened_);
    if (spec_.erosion.on) {
      f.set("eroded_disks", eroded_[0]);
      f.set("eroded_mass", eroded_[1]);
    }
    f.set("deposit_time", deposit_time_ >= 0 ? core::Json(deposit_time_) : core::Json());
    return Summary{spec_.summary, std::move(f)};
  }

  void checkpoint(core::Archive& ar) override {
    ar.tag("landslide");
    ar(level_, front0_, front_, fail_time_, fail_level_, peak_max_, peak_mean_, prev_front_,
       prev_time_, moving_.count, streak_time_, streak_level_, resting_.count, deposit_time_,
       eroded_[0], eroded_[1]);
  }

 private:
  /// Erosion, between steps: the disks whose centres are in the window leave the run
  /// (collective: every rank calls remove_disks at the same steps).
  void erode(solver::Simulation& sim) {
    eroded_step_[0] = eroded_step_[1] = 0;
    const LandslideSpec::Erosion& e = spec_.erosion;
    Vec2 lo, hi;
    if (!e.on || sim.step_index() % e.every != 0 || !e.window(sim.time(), lo, hi)) return;
    const auto& d = sim.disks();
    std::vector<GlobalId> ids;
    double mass = 0;
    for (Index k = 0; k < d.n_local(); ++k) {
      const Vec2& x = d.position()[k];
      if (x.x() >= lo.x() && x.x() <= hi.x() && x.y() >= lo.y() && x.y() <= hi.y()) {
        ids.push_back(d.global_id()[k]);
        mass += d.mass()[k];
      }
    }
    eroded_step_[0] = static_cast<double>(sim.remove_disks(ids));
    global_sum(sim, &mass, 1);
    eroded_step_[1] = mass;
    eroded_[0] += eroded_step_[0];
    eroded_[1] += eroded_step_[1];
  }

  /// D: a disk's displacement from where it was in the prepared slope (m).
  Real slip_of(const bodies::DiskStore& d, std::size_t k) const {
    return (d.position()[k] - slope_.position[static_cast<std::size_t>(d.global_id()[k])]).norm();
  }

  /// The area of a disk (centre x, radius r) below the water table, its circular segment. A
  /// table at or below SR (h_w <= 0) is a dry slope: the disks resting on SR, a hair into it,
  /// have no slivers under water.
  Real area_under_water(const Vec2& x, Real r) const {
    if (!(level_ > 0)) return 0;
    const LineFrame& sr = lines_[0];
    return geometry::disk_area_below(r, level_ - (x - sr.a).dot(sr.n));
  }

  /// The observables after a step (collective).
  void measure(solver::Simulation& sim) {
    const auto& d = sim.disks();
    // Sums: mass, m v^2, m |v|, m x, m y, weakened, submerged, U, m D; maxima: |v|, front.
    double s[9] = {0, 0, 0, 0, 0, 0, local_submerged_, local_u_, 0};
    double mx[2] = {0, -std::numeric_limits<double>::infinity()};
    for (Index k = 0; k < d.n_local(); ++k) {
      const Real m = d.mass()[k], v = d.velocity()[k].norm();
      s[0] += m;
      s[1] += m * v * v;
      s[2] += m * v;
      s[3] += m * d.position()[k].x();
      s[4] += m * d.position()[k].y();
      s[5] += weak_.full(d.material()[k]) ? 1 : 0;
      s[8] += m * slip_of(d, static_cast<std::size_t>(k));
      mx[0] = std::max(mx[0], v);
      mx[1] = std::max(mx[1], d.position()[k].x() + d.radius()[k]);
    }
    global_sum(sim, s, 9);
    if (sim.coupling()) sim.coupling()->max(mx, 2);
    v_rms_ = s[0] > 0 ? std::sqrt(s[1] / s[0]) : 0;
    v_mean_ = s[0] > 0 ? s[2] / s[0] : 0;
    if (s[0] > 0) centre_ = Vec2(s[3] / s[0], s[4] / s[0]);
    weakened_ = s[5];
    submerged_ = s[6];
    u_sr_ = s[7];
    v_max_ = mx[0];
    mass_ = s[0];
    mean_slip_ = s[0] > 0 ? s[8] / s[0] : 0;
    const Real dt = sim.time() - prev_time_;
    if (mass_ > 0) {  // no disk left (all eroded): the front and the centre stay where they were
      v_front_ = dt > 0 ? (mx[1] - prev_front_) / dt : 0;
      prev_front_ = front_ = mx[1];
    } else {
      v_front_ = 0;
    }
    prev_time_ = sim.time();
    // Contact forces on the lines in their frames: the disks push the line along -n.
    for (std::size_t l = 0; l < 3; ++l) {
      forces_[l][0] = forces_[l][1] = 0;
      if (lines_[l].wall < 0) continue;
      const Vec2 r = sim.walls()[static_cast<std::size_t>(lines_[l].wall)].reaction();
      forces_[l][0] = -r.dot(lines_[l].n);
      forces_[l][1] = r.dot(lines_[l].t);
    }
  }

  LandslideSpec spec_;
  prep::PreparedSlope slope_;
  WeakeningTable weak_;
  std::vector<LineFrame> lines_;  ///< SR, BF, SS (wall -1 when the section has none)
  Vec2 gravity_;
  Real mean_d_ = 1, v_ref_ = 1, cos_dip_ = 1;
  Real level_ = 0;
  Vec2 base_acc_ = Vec2::Zero();
  double local_u_ = 0, local_submerged_ = 0;
  Real u_sr_ = 0, forces_[3][2] = {{0, 0}, {0, 0}, {0, 0}};
  Real v_rms_ = 0, v_mean_ = 0, v_max_ = 0, v_front_ = 0, front_ = 0, front0_ = 0;
  Real prev_front_ = 0, prev_time_ = 0, mass_ = 0, mean_slip_ = 0;
  Vec2 centre_ = Vec2::Zero();
  Real weakened_ = 0, submerged_ = 0;
  Real fail_time_ = -1, fail_level_ = 0, peak_max_ = 0, peak_mean_ = 0;
  static constexpr std::int64_t kFailureSteps = 10;
  QuietSteps moving_{kFailureSteps, 0};  ///< consecutive steps with the mass moving
  Real streak_time_ = 0, streak_level_ = 0;
  QuietSteps resting_{1, 0};  ///< after the failure: consecutive steps with the mass at rest
  Real deposit_time_ = -1;
  std::int64_t planned_steps_ = 0, last_step_ = 0;
  bool ended_ = false;              ///< the run ended here (no disk left)
  double eroded_[2] = {0, 0};       ///< disks and mass removed so far
  double eroded_step_[2] = {0, 0};  ///< ... before the last step
};

}  // namespace

ProtocolRun make_landslide(const scenes::SceneSpec& scene, int rank, int n_ranks) {
  const LandslideSpec* spec = scene.find_section<LandslideSpec>();
  const SlopeSpec* slope_spec = scene.find_section<SlopeSpec>();
  TALUS_REQUIRE(spec && slope_spec, "make_landslide without [landslide] and [slope]");
  prep::PreparedSlope slope = prep::read_slope(slope_spec->file);
  detail::require_same_preparation(slope.preparation, slope_spec->resolved_toml(),
                                   scene.source_file, slope_spec->line, "slope", slope_spec->file);
  // Materials: the scene's, then the weakened twins of each layer material (one for the step
  // law, weakening_levels for the linear one).
  const int n_base = static_cast<int>(scene.materials.size());
  std::vector<int> layer_mat;
  for (const std::string& m : slope.layer_materials)
    layer_mat.push_back(scenes::material_index(scene, m, slope_spec->line, "slope.layers"));
  WeakeningTable weak;
  weak.levels = spec->weakening == "linear" ? static_cast<int>(spec->weakening_levels) : 1;
  weak.twin.assign(static_cast<std::size_t>(n_base), {});
  std::vector<std::string> names;
  for (int m = 0; m < n_base; ++m) {
    names.push_back(scene.materials[static_cast<std::size_t>(m)].name);
    weak.base.push_back(m);
    weak.level.push_back(0);
  }
  for (int m : layer_mat) {
    auto& twins = weak.twin[static_cast<std::size_t>(m)];
    if (!twins.empty()) continue;
    twins.push_back(m);
    for (int j = 1; j <= weak.levels; ++j) {
      twins.push_back(static_cast<int>(names.size()));
      weak.base.push_back(m);
      weak.level.push_back(j);
      names.push_back(scene.materials[static_cast<std::size_t>(m)].name + "~weakened" +
                      (weak.levels > 1 ? std::to_string(j) + "/" + std::to_string(weak.levels)
                                       : std::string()));
    }
  }
  const int next = static_cast<int>(names.size());
  const auto base_of = [&](int m) { return weak.base[static_cast<std::size_t>(m)]; };
  // The wall lines and the materials of the rupture surface(s).
  std::vector<bodies::Wall> walls;
  std::vector<int> sr_mats;
  LineFrame frames[3];
  Vec2 centre = Vec2::Zero();
  for (const Vec2& p : slope.position) centre += p;
  centre /= static_cast<Real>(std::max<std::size_t>(slope.position.size(), 1));
  for (std::size_t w = 0; w < slope.walls.size(); ++w) {
    const prep::SlopeWall& sw = slope.walls[w];
    const int m = scenes::material_index(scene, sw.material, slope_spec->line, "slope.walls");
    walls.push_back(detail::fixed_line_wall(sw.name, sw.points, m));
    const int slot = sw.role == "rupture_surface"      ? 0
                     : sw.role == "frontal_buttress"   ? 1
                     : sw.role == "separation_surface" ? 2
                                                       : -1;
    if (slot == 0) sr_mats.push_back(m);
    if (slot >= 0 && frames[slot].wall < 0)
      frames[slot] = line_frame(sw, static_cast<int>(w), centre);
  }
  if (frames[0].wall < 0)
    throw InputError({Diagnostic{scene.source_file, spec->line, "landslide",
                                 "the slope has no rupture_surface line: the water table is "
                                 "parallel to it"}});
  contacts::LawTable base = scenes::law_table(scene);
  contacts::LawTable laws(next);
  for (int a = 0; a < next; ++a)
    for (int b = a; b < next; ++b) {
      contacts::PairLaw l = base.get(base_of(a), base_of(b));
      if (!l.defined) continue;
      // A twin of level j with SR: its layer's friction lowered by j / levels of the drop.
      const int j = std::max(weak.level[static_cast<std::size_t>(a)],
                             weak.level[static_cast<std::size_t>(b)]);
      const int other = weak.level[static_cast<std::size_t>(a)] > 0 ? base_of(b) : base_of(a);
      if (j > 0 && std::find(sr_mats.begin(), sr_mats.end(), other) != sr_mats.end())
        l.friction += (spec->weakened_friction - l.friction) * j / weak.levels;
      laws.set(a, b, l);
    }
  // This rank's share of the disks, in their layers' materials.
  const std::size_t n = slope.radius.size();
  std::vector<Real> density(n);
  std::vector<int> material(n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto l = static_cast<std::size_t>(slope.layer[k]);
    density[k] = slope.layer_density[l];
    material[k] = layer_mat[l];
  }
  detail::SampleDisks sd =
      detail::distribute_disks(slope.position, slope.radius, density, material, rank, n_ranks);
  ProtocolRun run;
  run.plan.simulation = std::make_unique<solver::Simulation>(
      std::move(sd.disks), std::move(walls), std::move(laws), geometry::PeriodicBox{},
      scenes::step_settings(scene, sd.r_min), scenes::nlgs_settings(scene.solver));
  run.plan.n_steps = detail::step_cap(scene.solver);
  run.plan.output = scene.output;
  run.plan.parallel = scene.parallel;
  run.material_names = std::move(names);
  auto landslide = std::make_unique<Landslide>(
      *spec, std::move(slope), std::move(weak),
      std::vector<LineFrame>{frames[0], frames[1], frames[2]}, scene.gravity);
  landslide->set_planned_steps(run.plan.n_steps);
  run.protocol = std::move(landslide);
  return run;
}

}  // namespace talus::protocols
