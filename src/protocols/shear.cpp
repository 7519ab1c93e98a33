#include "talus/protocols/shear.hpp"

#include "protocol_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "talus/analysis/fabric.hpp"
#include "talus/analysis/populations.hpp"
#include "talus/analysis/stress.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/io/h5md_writer.hpp"
#include "talus/io/run_layout.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/prep/sample_file.hpp"
#include "talus/protocols/prepared_sample.hpp"

namespace talus::protocols {

using detail::find_law;

namespace {

class ShearTest final : public Protocol {
 public:
  ShearTest(const scenes::SceneSpec& spec, const prep::PreparedSample& sample)
      : s_(shear_spec(spec)),
        sample_file_(sample_spec(spec).file),
        length_(sample.x_right - sample.x_left),
        y_floor_(sample.y_floor),
        y_top0_(sample.y_top),
        density_(sample.density),
        n_disks_(static_cast<std::int64_t>(sample.radius.size())) {
    Real sum_d = 0;
    for (Real r : sample.radius) {
      sum_d += 2 * r;
      area_ += kPi * r * r;
    }
    mean_d_ = sum_d / static_cast<Real>(n_disks_);
    v_ref_ = std::sqrt(s_.pressure / density_);
    if (const auto* l = find_law(spec, sample_spec(spec).material, sample_spec(spec).material)) {
      friction_ = l->friction;
      rolling_ = l->rolling_friction;
    }
    if (const auto* l =
            find_law(spec, sample_spec(spec).material, sample_spec(spec).wall_material)) {
      wall_friction_ = l->friction;
      wall_rolling_ = l->rolling_friction;
    }
    dt_ = spec.solver.dt;
  }

  std::string name() const override { return "shear"; }

  void start(solver::Simulation& sim) override {
    top_ = sim.wall_index("top");
    // With force windows the network measures exist from the first windowed snapshot on.
    if (sim.force_window_length() > 1) anisotropy_ = z_ = std::numeric_limits<Real>::quiet_NaN();
    update(sim);
    std::ostringstream os;
    os << "simple shear: sigma = " << s_.pressure << " N/m on the top wall, " << n_disks_
       << " disks, period " << length_ << " m, H0 = " << height_ << " m; top wall at up to "
       << s_.velocity << " m/s (ramp " << s_.ramp_time << " s) to gamma = " << s_.gamma;
    log::info(os.str());
  }

  void before_step(solver::Simulation&) override {}

  bool after_step(solver::Simulation& sim) override {
    const bodies::Wall& top = sim.walls()[static_cast<std::size_t>(top_)];
    const Real vx = top.velocity().x();
    // Cumulated shear strain: the top wall's displacement over the current height.
    gamma_ += sim.step_settings().dt * vx / height_;
    update(sim);
    ++steps_;
    // With force windows, the step of each windowed contact snapshot is analysed too, from
    // the window's mean forces (the snapshot's own measures).
    const bool window = sim.force_window_full();
    if (window || steps_ % s_.analysis_every == 0 || steps_ == 1) analyse(sim, window);
    rows_gamma_.push_back(gamma_);
    rows_mu_.push_back(mu_wall_);
    rows_nu_.push_back(nu_);
    rows_i_.push_back(inertial_);
    rows_mu_star_.push_back(mu_star_);
    if (gamma_ >= s_.gamma) {
      completed_ = true;
      return true;
    }
    return false;
  }

  std::vector<Observable> observables() const override {
    return {{"gamma", "", [this] { return gamma_; }},
            {"tau", "N m-1", [this] { return tau_; }},
            {"sigma", "N m-1", [this] { return sigma_; }},
            {"mu_wall", "", [this] { return mu_wall_; }},
            {"height", "m", [this] { return height_; }},
            {"volume", "m2", [this] { return length_ * height_; }},
            {"packing_fraction", "", [this] { return nu_; }},
            {"shear_rate", "s-1", [this] { return rate_; }},
            {"inertial_number", "", [this] { return inertial_; }},
            {"mu_star", "", [this] { return mu_star_; }},
            {"mu_star_s_nr", "", [this] { return partial_[0]; }},
            {"mu_star_ns_r", "", [this] { return partial_[1]; }},
            {"mu_star_s_r", "", [this] { return partial_[2]; }},
            {"mu_star_ns_nr", "", [this] { return partial_[3]; }},
            {"fabric_anisotropy", "", [this] { return anisotropy_; }},
            {"coordination", "", [this] { return z_; }}};
  }

  std::string progress() const override {
    std::ostringstream os;
    os << "shear  gamma " << std::fixed << std::setprecision(3) << gamma_ << "  tau/sigma "
       << std::setprecision(3) << mu_wall_ << "  mu* " << mu_star_ << "  nu "
       << std::setprecision(4) << nu_;
    return os.str();
  }
  double fraction_done() const override { return std::clamp(gamma_ / s_.gamma, 0.0, 1.0); }

  void finish(solver::Simulation&, io::H5mdWriter& writer) override {
    summarize();
    writer.write_attributes(io::layout::summary_group("shear"),
                            {{"completed", completed_ ? 1.0 : 0.0},
                             {"pressure", s_.pressure},
                             {"friction", friction_},
                             {"rolling_friction", rolling_},
                             {"gamma_from", from_},
                             {"gamma_to", to_},
                             {"mu_wall", mu_.mean},
                             {"mu_wall_error", mu_.error},
                             {"mu_star", mu_star_mean_.mean},
                             {"mu_star_error", mu_star_mean_.error},
                             {"packing_fraction", nu_mean_.mean},
                             {"packing_fraction_error", nu_mean_.error},
                             {"inertial_number", i_mean_.mean}},
                            {{"definition",
                              "critical state: means over gamma in [gamma_from, gamma_to], "
                              "standard errors from block averages"}});
  }

  std::optional<Summary> summary() const override {
    using core::Json;
    Json f = Json::object();
    f.set("sample_file", sample_file_).set("completed", completed_);
    f.set("parameters", Json::object()
                            .set("pressure", s_.pressure)
                            .set("velocity", s_.velocity)
                            .set("friction", friction_)
                            .set("rolling_friction", rolling_)
                            .set("wall_friction", wall_friction_)
                            .set("wall_rolling_friction", wall_rolling_)
                            .set("gamma", s_.gamma)
                            .set("n_disks", n_disks_)
                            .set("mean_diameter", mean_d_)
                            .set("dt", dt_));
    f.set("final", Json::object().set("gamma", gamma_).set("steps", steps_));
    f.set("critical_state", Json::object()
                                .set("gamma_window", Json::numbers({from_, to_}))
                                .set("rows", mu_.rows)
                                .set("mu_wall", mu_.mean)
                                .set("mu_wall_error", mu_.error)
                                .set("mu_star", mu_star_mean_.mean)
                                .set("mu_star_error", mu_star_mean_.error)
                                .set("packing_fraction", nu_mean_.mean)
                                .set("packing_fraction_error", nu_mean_.error)
                                .set("inertial_number", i_mean_.mean));
    return Summary{s_.summary, std::move(f)};
  }

 private:
  void update(const solver::Simulation& sim) {
    const bodies::Wall& top = sim.walls()[static_cast<std::size_t>(top_)];
    height_ = y_top0_ + top.displacement().y() - y_floor_;
    // The disks hold the wall back (reaction along -x) and push it up (+y).
    tau_ = -top.reaction().x() / length_;
    sigma_ = top.reaction().y() / length_;
    mu_wall_ = sigma_ > 0 ? tau_ / sigma_ : 0.0;
    nu_ = area_ / (length_ * height_);
    rate_ = top.velocity().x() / height_;
    inertial_ = std::abs(rate_) * mean_d_ / v_ref_;
  }

  /// On-the-fly analysis of the owned contacts, summed over the ranks: from this step's
  /// impulses, or (`window`) from the mean forces of the force window that ends at this step.
  /// With force windows (output.contacts_average) the measures of the force-carrying network,
  /// the coordination and the fabric anisotropy, are taken from the windows only (one-step
  /// counts depend on dt; docs/model.md, "Force windows") and hold between two snapshots; mu*
  /// and its partial terms, linear in the forces, come from every analysis.
  void analyse(solver::Simulation& sim, bool window) {
    const auto& info = sim.contacts().info();
    const auto& solve = sim.contacts().solve();
    const Real dt = sim.step_settings().dt;
    // Impulses over `span` seconds: one step's, or the window's sums.
    const Real span = window ? dt * static_cast<Real>(sim.force_window_steps()) : dt;
    analysis::StressAccumulator stress(analysis::WallPolicy::include);
    analysis::PopulationAccumulator pops{analysis::PopulationSettings{}};
    double fabric[4] = {0, 0, 0, 0};  // sum n_x n_x, n_x n_y, n_y n_y, force-carrying count
    for (std::size_t k = 0; k < info.size(); ++k) {
      const auto& ci = info[k];
      const auto& cs = solve[k];
      // The same sample as `talus analyse` builds from the contact snapshot of this step.
      analysis::ContactRecord rec;
      rec.i = ci.key.a;
      rec.j = ci.key.b;
      rec.wall = ci.wall >= 0;
      rec.normal = cs.n;
      rec.gap = ci.gap;
      rec.radius_i = cs.ri;
      rec.radius_j = cs.rj;
      const Real rn = window ? ci.window_rn : cs.rn, rt = window ? ci.window_rt : cs.rt;
      rec.force = (rn * cs.n + rt * perp_cw(cs.n)) / span;
      rec.moment = (window ? ci.window_rs : cs.rs) / span;
      const auto& law = sim.laws().at_index(ci.law);
      rec.mu_s = law.friction;
      rec.mu_r = law.rolling_friction;
      const analysis::ContactSample c = analysis::make_contact_sample(rec);
      stress.add(c);
      pops.add(c);
      if (c.fn > 0 && !c.wall) {
        fabric[0] += c.normal.x() * c.normal.x();
        fabric[1] += c.normal.x() * c.normal.y();
        fabric[2] += c.normal.y() * c.normal.y();
        fabric[3] += 1;
      }
    }
    std::vector<double> buf = stress.pack();
    const std::size_t ns = buf.size();
    const std::vector<double> pp = pops.pack();
    buf.insert(buf.end(), pp.begin(), pp.end());
    buf.insert(buf.end(), fabric, fabric + 4);
    if (sim.coupling()) sim.coupling()->sum(buf.data(), static_cast<int>(buf.size()));
    const Real volume = length_ * height_;
    const auto st = analysis::StressAccumulator::unpack(buf.data(), analysis::WallPolicy::include)
                        .result(volume);
    const auto po =
        analysis::PopulationAccumulator::unpack(buf.data() + ns, analysis::PopulationSettings{})
            .result(volume);
    // Stresses are compression-positive: for the top wall moving along +x, sigma_xy < 0.
    // mu* is reported with the sign of the shear, positive along the wall's motion.
    const Real sense = s_.velocity >= 0 ? -1.0 : 1.0;
    mu_star_ = sense * st.mu_star;
    for (int p = 0; p < 4; ++p)
      partial_[p] = sense * po[static_cast<analysis::Population>(p)].mu_star;
    const double* f = buf.data() + ns + pp.size();
    if (f[3] > 0 && (window || sim.force_window_length() <= 1)) {
      const Real fxx = f[0] / f[3], fxy = f[1] / f[3], fyy = f[2] / f[3];
      const Real half = 0.5 * (fxx - fyy);
      anisotropy_ = 4 * std::sqrt(half * half + fxy * fxy);  // a = 2 (F1 - F2)
      z_ = 2 * f[3] / static_cast<Real>(n_disks_);
    }
  }

  void summarize() {
    if (rows_gamma_.empty()) return;
    const Real end = rows_gamma_.back();
    from_ = s_.critical_from * end;
    to_ = s_.critical_to * end;
    std::vector<Real> mu, nu, in, ms;
    for (std::size_t k = 0; k < rows_gamma_.size(); ++k) {
      if (rows_gamma_[k] < from_ || rows_gamma_[k] > to_) continue;
      mu.push_back(rows_mu_[k]);
      nu.push_back(rows_nu_[k]);
      in.push_back(rows_i_[k]);
      ms.push_back(rows_mu_star_[k]);
    }
    mu_ = block_mean(mu, s_.blocks);
    nu_mean_ = block_mean(nu, s_.blocks);
    i_mean_ = block_mean(in, s_.blocks);
    mu_star_mean_ = block_mean(ms, s_.blocks);
  }

  void checkpoint(core::Archive& ar) override {
    ar.tag("shear");
    ar(steps_, gamma_, height_, tau_, sigma_, mu_wall_, nu_, rate_, inertial_, mu_star_,
       anisotropy_, z_);
    for (Real& p : partial_) ar(p);
    ar(completed_, rows_gamma_, rows_mu_, rows_nu_, rows_i_, rows_mu_star_, from_, to_);
  }

  ShearSpec s_;
  std::string sample_file_;
  Real length_, y_floor_, y_top0_, density_;
  std::int64_t n_disks_;
  Real area_ = 0, mean_d_ = 0, v_ref_ = 1;
  Real friction_ = 0, rolling_ = 0, wall_friction_ = 0, wall_rolling_ = 0, dt_ = 0;
  int top_ = 1;  // the wall "top"
  std::int64_t steps_ = 0;
  Real gamma_ = 0, height_ = 0, tau_ = 0, sigma_ = 0, mu_wall_ = 0, nu_ = 0, rate_ = 0;
  Real inertial_ = 0, mu_star_ = 0, anisotropy_ = 0, z_ = 0;
  Real partial_[4] = {0, 0, 0, 0};
  bool completed_ = false;
  std::vector<Real> rows_gamma_, rows_mu_, rows_nu_, rows_i_, rows_mu_star_;
  Real from_ = 0, to_ = 0;
  BlockMean mu_, nu_mean_, i_mean_, mu_star_mean_;
};

}  // namespace

// ---- the [shear] section --------------------------------------------------------------------

std::shared_ptr<scenes::ProtocolSection> read_shear_section(io::SectionReader& r,
                                                            const scenes::SceneSpec& scene) {
  using io::ge;
  using io::gt;
  auto spec = std::make_shared<ShearSpec>();
  auto& v = *spec;
  v.enabled = true;
  r.check_keys({"pressure", "velocity", "ramp_time", "gamma", "top_mass", "critical_window",
                "blocks", "analysis_every", "summary"});
  if (!r.root_has("sample"))
    r.error_here("needs a [sample] section (periodic = true): the test runs on a prepared sample");
  else if (!sample_spec(scene).periodic && r.root_is_table("sample"))
    r.error_at_root("sample", "sample.periodic",
                    "must be true for the simple shear test (the sample is periodic along x)");
  if (r.require("pressure")) r.real("pressure", v.pressure, gt(0));
  r.real("velocity", v.velocity, gt(0));
  r.real("ramp_time", v.ramp_time, ge(0));
  r.real("gamma", v.gamma, gt(0));
  r.real("top_mass", v.top_mass, ge(0));
  if (r.has("critical_window")) {
    std::vector<Real> w;
    if (r.numbers("critical_window", 2, w, "an array of 2 numbers [from, to]")) {
      if (!(w[0] >= 0 && w[1] > w[0] && w[1] <= 1)) {
        r.error("critical_window",
                "must be [a, b] with 0 <= a < b <= 1 (fractions of the final gamma)");
      } else {
        v.critical_from = w[0];
        v.critical_to = w[1];
      }
    }
  }
  r.integer32("blocks", v.blocks, ge(2));
  r.integer("analysis_every", v.analysis_every, ge(1));
  r.string("summary", v.summary);
  return spec;
}

std::string ShearSpec::resolved_toml() const {
  using io::toml_real;
  std::ostringstream os;
  os << "[shear]\npressure = " << toml_real(pressure) << "\nvelocity = " << toml_real(velocity)
     << "\nramp_time = " << toml_real(ramp_time) << "\ngamma = " << toml_real(gamma)
     << "\ntop_mass = " << toml_real(top_mass) << "\ncritical_window = ["
     << toml_real(critical_from) << ", " << toml_real(critical_to) << "]\nblocks = " << blocks
     << "\nanalysis_every = " << io::toml_integer(analysis_every)
     << "\nsummary = " << io::toml_string(summary) << "\n";
  return os.str();
}

const ShearSpec& shear_spec(const scenes::SceneSpec& scene) {
  return scene.section_or_default<ShearSpec>();
}

// ---- block means ----------------------------------------------------------------------------

BlockMean block_mean(const std::vector<Real>& values, int blocks) {
  BlockMean b;
  b.rows = static_cast<std::int64_t>(values.size());
  if (values.empty()) {
    b.mean = b.error = std::numeric_limits<Real>::quiet_NaN();
    return b;
  }
  double sum = 0;
  for (Real v : values) sum += v;
  b.mean = sum / static_cast<double>(values.size());
  const std::size_t nb =
      std::min<std::size_t>(static_cast<std::size_t>(std::max(blocks, 1)), values.size());
  if (nb < 2) {
    b.error = std::numeric_limits<Real>::quiet_NaN();
    return b;
  }
  const std::size_t len = values.size() / nb;  // the last rows beyond nb * len are left out
  std::vector<double> means(nb, 0.0);
  for (std::size_t k = 0; k < nb; ++k) {
    for (std::size_t r = 0; r < len; ++r) means[k] += values[k * len + r];
    means[k] /= static_cast<double>(len);
  }
  double m = 0, v = 0;
  for (double x : means) m += x;
  m /= static_cast<double>(nb);
  for (double x : means) v += (x - m) * (x - m);
  v /= static_cast<double>(nb - 1);
  b.error = std::sqrt(v / static_cast<double>(nb));
  return b;
}

ProtocolRun make_shear(const scenes::SceneSpec& spec, int rank, int n_ranks) {
  TALUS_REQUIRE(shear_spec(spec).enabled && sample_spec(spec).enabled,
                "make_shear without [shear]");
  LoadedSample loaded = load_prepared_sample(
      spec, true, "the simple shear test needs a periodic sample (periodic = true in [sample])",
      rank, n_ranks);
  const prep::PreparedSample& sample = loaded.sample;
  const int wall_mat = loaded.wall_material;
  bodies::DiskStore& disks = loaded.disks;
  const Real area = loaded.area, mean_d = loaded.mean_d, r_min = loaded.r_min;
  const auto& sh = shear_spec(spec);
  const Real length = sample.x_right - sample.x_left;
  const Real h = sample.y_top - sample.y_floor;
  const Real top_mass = sh.top_mass > 0 ? sh.top_mass : sample.density * area * mean_d / h;
  bodies::AxisDrive drive_x, drive_y;
  drive_x.kind = bodies::AxisDrive::Kind::velocity;
  drive_x.value = sh.velocity;
  drive_x.ramp_time = sh.ramp_time;
  drive_y.kind = bodies::AxisDrive::Kind::force;
  drive_y.value = -sh.pressure * length;
  std::vector<bodies::Wall> walls;
  walls.emplace_back("floor", bodies::Wall::Shape::line,
                     std::vector<Vec2>{Vec2(sample.x_left, sample.y_floor)}, Vec2(0, 1), wall_mat,
                     bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
  walls.emplace_back("top", bodies::Wall::Shape::line,
                     std::vector<Vec2>{Vec2(sample.x_left, sample.y_top)}, Vec2(0, -1), wall_mat,
                     drive_x, drive_y, top_mass);
  ProtocolRun run;
  run.plan.simulation = std::make_unique<solver::Simulation>(
      std::move(disks), std::move(walls), scenes::law_table(spec),
      geometry::PeriodicBox(sample.x_left, sample.x_right), scenes::step_settings(spec, r_min),
      scenes::nlgs_settings(spec.solver));
  run.plan.n_steps = detail::step_cap(spec.solver);
  run.plan.output = spec.output;
  run.plan.parallel = spec.parallel;
  run.protocol = std::make_unique<ShearTest>(spec, sample);
  return run;
}

}  // namespace talus::protocols
