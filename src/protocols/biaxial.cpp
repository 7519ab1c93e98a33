#include "talus/protocols/biaxial.hpp"

#include "protocol_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/io/h5md_writer.hpp"
#include "talus/io/run_layout.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/prep/membrane.hpp"
#include "talus/prep/sample_file.hpp"
#include "talus/protocols/operations.hpp"
#include "talus/protocols/prepared_sample.hpp"

namespace talus::protocols {

using detail::find_law;
using detail::global_sum;
using detail::segment_wall;
using detail::step_cap;

namespace {

constexpr Real kDeg = 180.0 / kPi;

constexpr const char* kPeakRule =
    "the maximum of phi from the running means of sigma1 and sigma2 over a centred eps_q window "
    "of width `smoothing`, among the rows whose window fits in the test, in eps_q_range, before "
    "the smoothed phi first falls half-way from that maximum to the residual angle; the maximum "
    "must stand drop_deg above the residual; null when the test did not soften";
constexpr const char* kSummaryDefinition =
    "peak: maximum of the smoothed phi(eps_q) before the softening (see peak_status, "
    "docs/model.md); max_phi: largest phi of a single row; residual: phi of the mean sigma1, "
    "sigma2 over the eps_q window; psi = asin(-d eps_p / d eps_q) over the dilatancy window "
    "(> 0: dilation)";
constexpr std::int64_t kContainmentEvery = 10;  // steps between two containment checks

// ---- biaxial test ---------------------------------------------------------------------------

/// Mean of the last `length` values pushed (fewer at the start), kept as a running sum.
struct TrailingMean {
  std::size_t length = 1;
  std::deque<Real> window;
  double sum = 0;
  void push(Real v) {
    window.push_back(v);
    sum += v;
    if (window.size() > length) {
      sum -= window.front();
      window.pop_front();
    }
  }
  Real mean() const { return sum / static_cast<double>(window.size()); }
  bool full() const { return window.size() == length; }
  void clear() {
    window.clear();
    sum = 0;
  }
};

class BiaxialTest final : public Protocol {
 public:
  BiaxialTest(const scenes::SceneSpec& spec, const prep::PreparedSample& sample)
      : b_(biaxial_spec(spec)),
        sample_spec_(sample_spec(spec)),
        scene_file_(spec.source_file),
        left_(sample.membrane_left),
        right_(sample.membrane_right),
        loose_left_(sample.loose_left),
        loose_right_(sample.loose_right),
        y_floor_(sample.y_floor),
        y_top0_(sample.y_top),
        density_(sample.density),
        n_disks_(static_cast<std::int64_t>(sample.radius.size())) {
    force_.length = pull_.length = static_cast<std::size_t>(b_.average_steps);
    quiet_.needed = b_.static_steps;
    // Slots: left chain, right chain, then the loose disks of each side.
    slot_.assign(sample.radius.size(), -1);
    int next = 0;
    for (const auto* list : {&left_, &right_, &loose_left_, &loose_right_})
      for (GlobalId g : *list) slot_[static_cast<std::size_t>(g)] = next++;
    const std::size_t nc = static_cast<std::size_t>(next);
    side_of_slot_.assign(nc, 1);
    for (std::size_t k = 0; k < left_.size(); ++k) side_of_slot_[k] = 0;
    for (std::size_t k = 0; k < loose_left_.size(); ++k)
      side_of_slot_[left_.size() + right_.size() + k] = 0;
    cx_.assign(nc, 0);
    cy_.assign(nc, 0);
    cr_.assign(nc, 0);
    // Disks already outside the chains in the prepared sample (pinched between a chain and
    // its wall) are not confined by the membranes: the containment check leaves them out.
    outside0_.assign(sample.radius.size(), 0);
    if (!left_.empty() && !right_.empty()) {
      std::vector<Vec2> pl, pr;
      for (GlobalId g : left_) pl.push_back(sample.position[static_cast<std::size_t>(g)]);
      for (GlobalId g : right_) pr.push_back(sample.position[static_cast<std::size_t>(g)]);
      const auto poly = prep::membrane_polygon(pl, pr, y_floor_, y_top0_);
      for (std::size_t g = 0; g < sample.radius.size(); ++g)
        if (slot_[g] < 0 && prep::distance_outside(poly, sample.position[g]) > sample.radius[g])
          outside0_[g] = 1;
    }
    Real sum_d = 0;
    for (Real r : sample.radius) sum_d += 2 * r;
    mean_d_ = sum_d / static_cast<Real>(sample.radius.size());
    v_ref_ = std::sqrt(b_.pressure / density_);
    gap_fraction_ = sample_spec_.membrane_gap;
    if (const auto* l = find_law(spec, sample_spec_.material, sample_spec_.material)) {
      friction_ = l->friction;
      rolling_ = l->rolling_friction;
      bond_strength_ = l->bond_strength;
    }
    if (const auto* l = find_law(spec, sample_spec_.material, sample_spec_.wall_material))
      wall_friction_ = l->friction;
    dt_ = spec.solver.dt;
    tolerance_ = spec.solver.tolerance;
    criterion_ = spec.solver.criterion;
  }

  std::string name() const override { return "biaxial"; }

  void start(solver::Simulation& sim) override {
    floor_ = sim.wall_index("floor");
    top_ = sim.wall_index("top");
    std::vector<std::pair<GlobalId, GlobalId>> pairs;
    for (const auto* chain : {&left_, &right_})
      for (std::size_t k = 0; k + 1 < chain->size(); ++k)
        pairs.emplace_back((*chain)[k], (*chain)[k + 1]);
    double linked = static_cast<double>(sim.add_links(pairs, gap_fraction_, b_.membrane_stretch));
    global_sum(sim, &linked, 1);
    if (static_cast<std::size_t>(linked) != pairs.size()) {
      std::ostringstream os;
      os << "membranes: only " << linked << " of the " << pairs.size()
         << " chain links were found among the contacts (the sample file does not match its "
            "disks?)";
      throw RuntimeError(os.str());
    }
    // Each chain's ends anchored to the floor and the top wall (they slide along it, do not
    // leave it), and not cemented: docs/model.md, "Membranes".
    std::vector<std::pair<GlobalId, int>> anchors;
    std::vector<GlobalId> ends;
    if (b_.anchor_membranes)
      for (const auto* chain : {&left_, &right_}) {
        if (chain->empty()) continue;
        anchors.emplace_back(chain->front(), floor_);
        anchors.emplace_back(chain->back(), top_);
        ends.push_back(chain->front());
        ends.push_back(chain->back());
      }
    double anchored = 0;
    if (!anchors.empty()) {
      anchored = static_cast<double>(sim.anchor_to_walls(anchors));
      global_sum(sim, &anchored, 1);
      if (static_cast<std::size_t>(anchored) != anchors.size())
        log::global_warning("biaxial: only " + std::to_string(static_cast<int>(anchored)) +
                            " of the " + std::to_string(anchors.size()) +
                            " membrane ends are near their wall and anchored to it");
    }
    double bonds = 0;
    if (sim.laws().any_bonds()) bonds = static_cast<double>(sim.create_bonds(ends));
    global_sum(sim, &bonds, 1);
    gather(sim);
    update_geometry(sim);
    std::ostringstream os;
    os << "biaxial test: p = " << b_.pressure << " N/m, membranes of " << left_.size() << " and "
       << right_.size() << " disks (" << pairs.size() << " links, " << anchored
       << " ends anchored; " << loose_left_.size() + loose_right_.size()
       << " loose disks loaded too), " << bonds
       << " cement bonds; confinement until static, then the top wall down at up to " << b_.v_max
       << " m/s (ramp " << b_.ramp_time << " s) to eps1 = " << b_.axial_strain;
    log::info(os.str());
    const auto n_out = std::count(outside0_.begin(), outside0_.end(), 1);
    if (n_out > 0)
      log::info("biaxial: " + std::to_string(n_out) +
                " disk(s) of the prepared sample lie outside the membrane chains (not confined; "
                "left out of the containment check)");
  }

  void before_step(solver::Simulation& sim) override {
    const Real y_top = top_y(sim);
    // Each side: its disks (chain and loose) sorted by height share p H.
    const Real total =
        apply_membrane_loads(sim, slot_, cy_, side_of_slot_, y_floor_, y_top, b_.pressure);
    sigma2_ = 0.5 * total / (y_top - y_floor_);
    if (stage_ == 0) {
      // Confinement: p on the top wall over the sample's current mean width (the wall itself
      // is longer than the sample, so a pressure drive would overload it).
      push_wall(sim, top_, 1, -b_.pressure * width_);
    }
  }

  bool after_step(solver::Simulation& sim) override {
    width_before_ = width_;
    gather(sim);
    update_geometry(sim);
    ++stage_steps_;
    if (stage_steps_ % kContainmentEvery == 0 && check_containment(sim)) return true;
    const bodies::Wall& top = sim.walls()[static_cast<std::size_t>(top_)];
    // Trailing mean of the grains' force on the top wall over average_steps (reset when
    // shearing starts): its reaction without the anchors' pull, which is the membranes'.
    force_step_ = top.reaction().y() + pull_step_;
    force_.push(force_step_);
    pull_.push(pull_step_);
    sigma1_step_ = force_step_ / width_;
    sigma1_ = force_.mean() / width_;
    anchor_pull_ = pull_.mean() / width_;
    phi_deg_ =
        sigma1_ + sigma2_ > 0
            ? std::asin(std::clamp((sigma1_ - sigma2_) / (sigma1_ + sigma2_), -1.0, 1.0)) * kDeg
            : 0.0;
    if (stage_ == 0) {
      // Static when the sample's boundaries are: the top wall and the mean width (rattlers
      // may keep moving in their cages).
      const Real limit = b_.static_velocity * v_ref_;
      const Real width_rate = std::abs(width_ - width_before_) / sim.step_settings().dt;
      const bool still = quiet_.observe(std::abs(top.velocity().y()) < limit && width_rate < limit);
      const bool settled = stage_steps_ >= b_.confine_min_steps && still;
      if (settled || stage_steps_ >= b_.confine_max_steps) {
        if (!settled)
          log::global_warning("biaxial: the confinement did not reach the static criterion in " +
                              std::to_string(stage_steps_) +
                              " steps (confine_max_steps); shearing anyway");
        start_shear(sim);
      }
      return false;
    }
    eps1_ = -(height_ - h0_) / h0_;
    eps2_ = -(width_ - l0_) / l0_;
    const Real rate = std::abs(top.velocity().y()) / height_;
    inertial_ = rate * mean_d_ / v_ref_;
    inertial_max_ = std::max(inertial_max_, inertial_);
    // The summary uses the rows whose force window is full (the first average_steps of the
    // shear stage hold the start-up).
    if (force_.full())
      rows_.push_back(BiaxialRow{eps1_ - eps2_, eps1_ + eps2_, sigma1_, sigma2_, phi_deg_});
    if (eps1_ >= b_.axial_strain) {
      completed_ = true;
      return true;
    }
    return false;
  }

  std::vector<Observable> observables() const override {
    return {{"stage", "", [this] { return static_cast<double>(stage_); }},
            {"sigma1", "N m-1", [this] { return sigma1_; }},
            {"sigma1_step", "N m-1", [this] { return sigma1_step_; }},
            {"sigma2", "N m-1", [this] { return sigma2_; }},
            {"eps1", "", [this] { return eps1_; }},
            {"eps2", "", [this] { return eps2_; }},
            {"eps_q", "", [this] { return eps1_ - eps2_; }},
            {"eps_p", "", [this] { return eps1_ + eps2_; }},
            {"height", "m", [this] { return height_; }},
            {"width", "m", [this] { return width_; }},
            {"phi_deg", "degree", [this] { return phi_deg_; }},
            {"inertial_number", "", [this] { return inertial_; }},
            {"rms_speed", "m s-1", [this] { return v_rms_; }},
            {"anchor_pull", "N m-1", [this] { return anchor_pull_; }}};
  }

  std::string failure() const override { return failure_; }

  std::string progress() const override {
    std::ostringstream os;
    if (stage_ == 0) {
      os << "confinement  speeds/sqrt(p/rho) " << std::scientific << std::setprecision(2)
         << v_rms_ / v_ref_;
    } else {
      os << "shear  eps1 " << std::fixed << std::setprecision(4) << eps1_ << "  phi "
         << std::setprecision(1) << phi_deg_ << " deg  eps_p " << std::setprecision(4)
         << eps1_ + eps2_;
    }
    return os.str();
  }
  double fraction_done() const override {
    return stage_ == 0 ? -1.0 : std::clamp(eps1_ / b_.axial_strain, 0.0, 1.0);
  }

  void finish(solver::Simulation& sim, io::H5mdWriter& writer) override {
    (void)sim;
    summary_ = summarize_biaxial(rows_, b_);
    const auto& s = summary_;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    writer.write_attributes(io::layout::summary_group("biaxial"),
                            {{"completed", completed_ ? 1.0 : 0.0},
                             {"pressure", b_.pressure},
                             {"friction", friction_},
                             {"rolling_friction", rolling_},
                             {"bond_strength", bond_strength_},
                             {"peak_phi_deg", s.has_peak ? s.peak_phi_deg : nan},
                             {"peak_eps_q", s.has_peak ? s.peak_eps_q : nan},
                             {"peak_sigma1", s.has_peak ? s.peak_sigma1 : nan},
                             {"peak_sigma2", s.has_peak ? s.peak_sigma2 : nan},
                             {"peak_window_from", s.has_peak ? s.peak.window_from : nan},
                             {"peak_window_to", s.has_peak ? s.peak.window_to : nan},
                             {"softening_eps_q", s.has_peak ? s.peak.softening_eps_q : nan},
                             {"peak_smoothing", b_.peak_smoothing},
                             {"peak_drop_deg", b_.peak_drop},
                             {"peak_eps_q_from", s.peak_from},
                             {"peak_eps_q_to", s.peak_to},
                             {"max_phi_deg", s.has_max ? s.max_phi_deg : nan},
                             {"max_eps_q", s.has_max ? s.max_eps_q : nan},
                             {"residual_phi_deg", s.has_residual ? s.residual_phi_deg : nan},
                             {"residual_eps_q_from", s.residual_from},
                             {"residual_eps_q_to", s.residual_to},
                             {"psi_deg", s.has_dilatancy ? s.psi_deg : nan},
                             {"dilatancy_eps_q_from", s.dilatancy_from},
                             {"dilatancy_eps_q_to", s.dilatancy_to},
                             {"inertial_number_max", inertial_max_},
                             {"H0", h0_},
                             {"L0", l0_}},
                            {{"definition", kSummaryDefinition},
                             {"failure", failure_},
                             {"peak_status", analysis::peak_status_name(s.peak.status)}});
  }

  std::optional<Summary> summary() const override {
    using core::Json;
    const auto& s = summary_;
    Json f = Json::object();
    f.set("sample_file", sample_spec_.file).set("completed", completed_);
    if (!failure_.empty()) f.set("failure", failure_);
    f.set("parameters", Json::object()
                            .set("pressure", b_.pressure)
                            .set("friction", friction_)
                            .set("rolling_friction", rolling_)
                            .set("bond_strength", bond_strength_)
                            .set("wall_friction", wall_friction_)
                            .set("v_max", b_.v_max)
                            .set("ramp_time", b_.ramp_time)
                            .set("axial_strain", b_.axial_strain)
                            .set("anchor_membranes", b_.anchor_membranes)
                            .set("n_disks", n_disks_)
                            .set("mean_diameter", mean_d_)
                            .set("dt", dt_)
                            .set("tolerance", tolerance_)
                            .set("criterion", criterion_));
    f.set("initial",
          Json::object().set("H0", h0_).set("L0", l0_).set("confinement_steps", confine_steps_));
    f.set("final", Json::object()
                       .set("eps1", eps1_)
                       .set("eps_q", eps1_ - eps2_)
                       .set("eps_p", eps1_ + eps2_)
                       .set("shear_steps", rows_.size()));
    f.set("peak", !s.has_peak ? Json()
                              : Json::object()
                                    .set("phi_deg", s.peak_phi_deg)
                                    .set("eps_q", s.peak_eps_q)
                                    .set("sigma1", s.peak_sigma1)
                                    .set("sigma2", s.peak_sigma2)
                                    .set("eps_q_window",
                                         Json::numbers({s.peak.window_from, s.peak.window_to}))
                                    .set("rows", s.peak.window_rows)
                                    .set("softening_eps_q", s.peak.softening_eps_q)
                                    .set("softening_phi_deg", s.peak.softening_phi_deg));
    // How the peak was looked for, and what the search found when there is no peak.
    const bool any = s.peak.status == analysis::PeakStatus::found ||
                     s.peak.status == analysis::PeakStatus::no_softening ||
                     s.peak.status == analysis::PeakStatus::no_residual;
    f.set("peak_search",
          Json::object()
              .set("status", analysis::peak_status_name(s.peak.status))
              .set("smoothing", b_.peak_smoothing)
              .set("drop_deg", b_.peak_drop)
              .set("eps_q_range", Json::numbers({s.peak_from, s.peak_to}))
              .set("candidates", s.peak.candidates)
              .set("smoothed_max",
                   any ? Json::object().set("phi_deg", s.peak.phi_deg).set("eps_q", s.peak.eps_q)
                       : Json())
              .set("rule", kPeakRule));
    f.set("max_phi", !s.has_max ? Json()
                                : Json::object()
                                      .set("phi_deg", s.max_phi_deg)
                                      .set("eps_q", s.max_eps_q)
                                      .set("sigma1", s.max_sigma1)
                                      .set("sigma2", s.max_sigma2));
    f.set("residual", !s.has_residual ? Json()
                                      : Json::object()
                                            .set("phi_deg", s.residual_phi_deg)
                                            .set("phi_std_deg", s.residual_phi_std_deg)
                                            .set("sigma1", s.residual_sigma1)
                                            .set("sigma2", s.residual_sigma2)
                                            .set("eps_q_window",
                                                 Json::numbers({s.residual_from, s.residual_to}))
                                            .set("rows", s.residual_rows));
    f.set("dilatancy",
          !s.has_dilatancy
              ? Json()
              : Json::object()
                    .set("psi_deg", s.psi_deg)
                    .set("eps_q_window", Json::numbers({s.dilatancy_from, s.dilatancy_to}))
                    .set("rows", s.dilatancy_rows));
    f.set("inertial_number_max", inertial_max_);
    return Summary{b_.summary, std::move(f)};
  }

 private:
  Real top_y(const solver::Simulation& sim) const {
    return y_top0_ + sim.walls()[static_cast<std::size_t>(top_)].displacement().y();
  }

  /// Positions of the membrane disks (and the rms speed) over all ranks.
  void gather(solver::Simulation& sim) {
    const std::size_t nc = cx_.size();
    std::vector<double> buf(3 * nc + 3, 0.0);
    buf[3 * nc + 2] = anchor_pull_on_top(sim);
    const auto& d = sim.disks();
    for (Index k = 0; k < d.n_local(); ++k) {
      buf[3 * nc] += d.mass()[k] * d.velocity()[k].squaredNorm();
      buf[3 * nc + 1] += d.mass()[k];
      const int s = slot_[static_cast<std::size_t>(d.global_id()[k])];
      if (s < 0) continue;
      const auto su = static_cast<std::size_t>(s);
      buf[3 * su] = d.position()[k].x();
      buf[3 * su + 1] = d.position()[k].y();
      buf[3 * su + 2] = d.radius()[k];
    }
    global_sum(sim, buf.data(), static_cast<int>(buf.size()));
    for (std::size_t k = 0; k < nc; ++k) {
      cx_[k] = buf[3 * k];
      cy_[k] = buf[3 * k + 1];
      cr_[k] = buf[3 * k + 2];
    }
    v_rms_ = buf[3 * nc + 1] > 0 ? std::sqrt(buf[3 * nc] / buf[3 * nc + 1]) : 0.0;
    pull_step_ = buf[3 * nc + 2];
  }

  /// This rank's part of the anchors' pull on the top wall (N/m, >= 0): the force of the
  /// anchored chain ends' links with the top wall when in tension (the only links to a wall).
  Real anchor_pull_on_top(const solver::Simulation& sim) const {
    Real pull = 0;
    const auto& info = sim.contacts().info();
    const auto& solve = sim.contacts().solve();
    for (std::size_t k = 0; k < info.size(); ++k)
      if (info[k].wall == top_ && info[k].bond == contacts::BondState::link && solve[k].rn < 0)
        pull += sim.contact_force(k).y();  // on the disk, towards the wall (+y)
    return pull;
  }

  void update_geometry(const solver::Simulation& sim) {
    const Real y_top = top_y(sim);
    height_ = y_top - y_floor_;
    // The chains only (in chain order) bound the sample.
    const std::size_t nl = left_.size(), nr = right_.size();
    std::vector<Vec2> pl, pr;
    std::vector<Real> rl, rr;
    for (std::size_t k = 0; k < nl + nr; ++k) {
      (k < nl ? pl : pr).emplace_back(cx_[k], cy_[k]);
      (k < nl ? rl : rr).push_back(cr_[k]);
    }
    width_ = prep::mean_width(pl, rl, pr, rr, y_floor_, y_top);
  }

  /// The containment check: a disk (not of the membranes, and inside them in the prepared
  /// sample) whose centre is outside the membrane polygon (prep::membrane_polygon) by more than
  /// its radius has left the sample;
  /// the test is then over (failure_). Every rank checks its disks; the counts are summed.
  bool check_containment(solver::Simulation& sim) {
    const std::size_t nl = left_.size(), nr = right_.size();
    if (nl == 0 || nr == 0) return false;
    std::vector<Vec2> pl, pr;
    for (std::size_t k = 0; k < nl + nr; ++k) (k < nl ? pl : pr).emplace_back(cx_[k], cy_[k]);
    const std::vector<Vec2> poly = prep::membrane_polygon(pl, pr, y_floor_, top_y(sim));
    const auto& d = sim.disks();
    double out[3] = {0, 0, 0};  // count, sum x, sum y
    for (Index k = 0; k < d.n_local(); ++k) {
      const auto g = static_cast<std::size_t>(d.global_id()[k]);
      if (slot_[g] >= 0 || outside0_[g]) continue;
      const Real dist = prep::distance_outside(poly, d.position()[k]);
      if (dist > d.radius()[k]) {
        out[0] += 1;
        out[1] += d.position()[k].x();
        out[2] += d.position()[k].y();
      }
    }
    global_sum(sim, out, 3);
    if (out[0] == 0) return false;
    std::ostringstream os;
    os << "biaxial: " << out[0]
       << " disk(s) left the sample through the membranes (around x = " << out[1] / out[0]
       << " m, y = " << out[2] / out[0] << " m) by step " << sim.step_index()
       << (stage_ == 0 ? " during the confinement" : "") << ", eps1 = " << eps1_
       << ": the test is not valid beyond this point and was stopped (summary: \"completed\": "
          "false, \"failure\")";
    failure_ = os.str();
    return true;
  }

  void start_shear(solver::Simulation& sim) {
    stage_ = 1;
    force_.clear();
    pull_.clear();
    confine_steps_ = stage_steps_;
    stage_steps_ = 0;
    h0_ = height_;
    l0_ = width_;
    ramp_wall_velocity(sim, top_, 1, -b_.v_max, b_.ramp_time);  // no jump in its speed
    std::ostringstream os;
    os << "biaxial: confined in " << confine_steps_ << " steps; shearing from H0 = " << h0_
       << " m, L0 = " << l0_ << " m at t = " << sim.time() << " s";
    log::info(os.str());
  }

  void checkpoint(core::Archive& ar) override {
    ar.tag("biaxial");
    ar(cx_, cy_, cr_, stage_, stage_steps_, quiet_.count, confine_steps_, height_, width_,
       width_before_, h0_, l0_, sigma1_, sigma2_, eps1_, eps2_, phi_deg_, inertial_);
    ar(inertial_max_, v_rms_, force_step_, sigma1_step_, force_.window, force_.sum, completed_,
       rows_);
    ar.tag("biaxial_anchors");
    ar(pull_step_, pull_.window, pull_.sum, anchor_pull_);
  }

  BiaxialSpec b_;
  SampleSpec sample_spec_;
  std::string scene_file_;
  std::vector<GlobalId> left_, right_, loose_left_, loose_right_;
  std::vector<int> slot_;          // membrane slot of each global id, -1 if none
  std::vector<char> outside0_;     // 1: outside the chains in the prepared sample (by global id)
  std::vector<int> side_of_slot_;  // 0 left, 1 right
  std::vector<Real> cx_, cy_, cr_;
  Real y_floor_, y_top0_, density_;
  std::int64_t n_disks_;
  Real mean_d_ = 0, v_ref_ = 1, gap_fraction_ = 0.02;
  Real friction_ = 0, rolling_ = 0, bond_strength_ = 0, wall_friction_ = 0;
  Real dt_ = 0, tolerance_ = 0;
  std::string criterion_;
  int stage_ = 0;
  int floor_ = 0, top_ = 1;  // the walls "floor" and "top"
  std::int64_t stage_steps_ = 0, confine_steps_ = 0;
  QuietSteps quiet_;  // the confinement's static criterion
  Real height_ = 0, width_ = 0, width_before_ = 0, h0_ = 0, l0_ = 0;
  Real sigma1_ = 0, sigma2_ = 0, eps1_ = 0, eps2_ = 0, phi_deg_ = 0, inertial_ = 0;
  Real inertial_max_ = 0, v_rms_ = 0;
  Real force_step_ = 0, sigma1_step_ = 0;
  // Trailing means over average_steps of the grains' force on the top wall and of the
  // anchors' pull on it (N/m), reset when shearing starts.
  TrailingMean force_, pull_;
  Real pull_step_ = 0, anchor_pull_ = 0;  // the anchors' pull on the top wall (N/m; per <L>)
  bool completed_ = false;
  std::string failure_;  // why the test was stopped early ("" if it was not)
  std::vector<BiaxialRow> rows_;
  BiaxialSummary summary_;
};

}  // namespace

// ---- the [biaxial] section ------------------------------------------------------------------

std::shared_ptr<scenes::ProtocolSection> read_biaxial_section(io::SectionReader& r,
                                                              const scenes::SceneSpec&) {
  using io::closed;
  using io::ge;
  using io::gt;
  using io::open_interval;
  auto spec = std::make_shared<BiaxialSpec>();
  auto& v = *spec;
  v.enabled = true;
  r.check_keys({"pressure", "v_max", "ramp_time", "axial_strain", "average_steps", "top_mass",
                "membrane_stretch", "anchor_membranes", "confine_max_steps", "confine_min_steps",
                "static_velocity", "static_steps", "residual_window", "residual_relative",
                "dilatancy_window", "peak_smoothing", "peak_window", "peak_drop", "summary"});
  if (!r.root_has("sample"))
    r.error_here("needs a [sample] section: the test runs on a prepared sample");
  if (r.require("pressure")) r.real("pressure", v.pressure, gt(0));
  r.real("v_max", v.v_max, gt(0));
  r.real("ramp_time", v.ramp_time, ge(0));
  r.real("axial_strain", v.axial_strain, open_interval(0, 1));
  r.integer("average_steps", v.average_steps, ge(1));
  r.real("top_mass", v.top_mass, ge(0));
  r.real("membrane_stretch", v.membrane_stretch, closed(0, 1));
  r.boolean("anchor_membranes", v.anchor_membranes);
  r.integer("confine_max_steps", v.confine_max_steps, ge(1));
  r.integer("confine_min_steps", v.confine_min_steps, ge(0));
  r.real("static_velocity", v.static_velocity, gt(0));
  r.integer("static_steps", v.static_steps, ge(1));
  r.boolean("residual_relative", v.residual_relative);
  auto window = [&](const char* key, Real& from, Real& to, bool fraction) {
    if (!r.has(key)) return;
    std::vector<Real> w;
    if (!r.numbers(key, 2, w, "an array of 2 numbers [from, to]")) return;
    if (!(w[0] >= 0 && w[1] > w[0] && (!fraction || w[1] <= 1))) {
      r.error(key, fraction ? "must be [a, b] with 0 <= a < b <= 1 (fractions of the final eps_q; "
                              "set residual_relative = false for eps_q values)"
                            : "must be [a, b] with 0 <= a < b (eps_q values)");
      return;
    }
    from = w[0];
    to = w[1];
  };
  window("residual_window", v.residual_from, v.residual_to, v.residual_relative);
  window("dilatancy_window", v.dilatancy_from, v.dilatancy_to, false);
  r.real("peak_smoothing", v.peak_smoothing, gt(0));
  window("peak_window", v.peak_from, v.peak_to, false);
  r.real("peak_drop", v.peak_drop, gt(0));
  r.string("summary", v.summary);
  return spec;
}

std::string BiaxialSpec::resolved_toml() const {
  // The peak settings are written when they are not the defaults: they change the summary,
  // not the run, and with the defaults left out the resolved text (over which a checkpoint's
  // scene hash is taken) is that of the versions before them.
  const BiaxialSpec defaults;
  using io::toml_integer;
  using io::toml_real;
  std::ostringstream os;
  os << "[biaxial]\npressure = " << toml_real(pressure) << "\nv_max = " << toml_real(v_max)
     << "\nramp_time = " << toml_real(ramp_time) << "\naxial_strain = " << toml_real(axial_strain)
     << "\naverage_steps = " << toml_integer(average_steps)
     << "\ntop_mass = " << toml_real(top_mass)
     << "\nmembrane_stretch = " << toml_real(membrane_stretch)
     << "\nanchor_membranes = " << io::toml_bool(anchor_membranes)
     << "\nconfine_max_steps = " << toml_integer(confine_max_steps)
     << "\nconfine_min_steps = " << toml_integer(confine_min_steps)
     << "\nstatic_velocity = " << toml_real(static_velocity)
     << "\nstatic_steps = " << toml_integer(static_steps) << "\nresidual_window = ["
     << toml_real(residual_from) << ", " << toml_real(residual_to) << "]"
     << "\nresidual_relative = " << io::toml_bool(residual_relative) << "\ndilatancy_window = ["
     << toml_real(dilatancy_from) << ", " << toml_real(dilatancy_to) << "]";
  if (peak_smoothing != defaults.peak_smoothing)
    os << "\npeak_smoothing = " << toml_real(peak_smoothing);
  if (peak_from != defaults.peak_from || peak_to != defaults.peak_to)
    os << "\npeak_window = [" << toml_real(peak_from) << ", " << toml_real(peak_to) << "]";
  if (peak_drop != defaults.peak_drop) os << "\npeak_drop = " << toml_real(peak_drop);
  os << "\nsummary = " << io::toml_string(summary) << "\n";
  return os.str();
}

const BiaxialSpec& biaxial_spec(const scenes::SceneSpec& scene) {
  return scene.section_or_default<BiaxialSpec>();
}

// ---- summary --------------------------------------------------------------------------------

BiaxialSummary summarize_biaxial(const std::vector<BiaxialRow>& rows, const BiaxialSpec& b) {
  BiaxialSummary s;
  if (rows.empty()) return s;
  std::size_t imax = 0;
  for (std::size_t k = 1; k < rows.size(); ++k)
    if (rows[k].phi_deg > rows[imax].phi_deg) imax = k;
  s.has_max = true;
  s.max_phi_deg = rows[imax].phi_deg;
  s.max_eps_q = rows[imax].eps_q;
  s.max_sigma1 = rows[imax].sigma1;
  s.max_sigma2 = rows[imax].sigma2;

  const Real eq_end = rows.back().eps_q;
  s.residual_from = b.residual_relative ? b.residual_from * eq_end : b.residual_from;
  s.residual_to = b.residual_relative ? b.residual_to * eq_end : b.residual_to;
  double s1 = 0, s2 = 0, sp = 0, spp = 0;
  std::int64_t n = 0;
  for (const auto& r : rows) {
    if (r.eps_q < s.residual_from || r.eps_q > s.residual_to) continue;
    s1 += r.sigma1;
    s2 += r.sigma2;
    sp += r.phi_deg;
    spp += r.phi_deg * r.phi_deg;
    ++n;
  }
  if (n > 0) {
    s.has_residual = true;
    s.residual_rows = n;
    s.residual_sigma1 = s1 / static_cast<double>(n);
    s.residual_sigma2 = s2 / static_cast<double>(n);
    const Real q =
        (s.residual_sigma1 - s.residual_sigma2) / (s.residual_sigma1 + s.residual_sigma2);
    s.residual_phi_deg = std::asin(std::clamp(q, -1.0, 1.0)) * kDeg;
    const double mean = sp / static_cast<double>(n);
    s.residual_phi_std_deg = std::sqrt(std::max(0.0, spp / static_cast<double>(n) - mean * mean));
  }

  // The peak is judged against the residual state, so it comes second.
  std::vector<analysis::StrengthRow> strength(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k)
    strength[k] = {rows[k].eps_q, rows[k].sigma1, rows[k].sigma2};
  analysis::PeakSettings ps;
  ps.smoothing = b.peak_smoothing;
  ps.drop = b.peak_drop;
  ps.start = b.peak_from;
  ps.end = b.peak_to >= 0 ? b.peak_to : s.residual_from;
  ps.residual_phi_deg =
      s.has_residual ? s.residual_phi_deg : std::numeric_limits<Real>::quiet_NaN();
  s.peak_from = ps.start;
  s.peak_to = ps.end;
  s.peak = analysis::find_peak(strength, ps);
  if (s.peak.status == analysis::PeakStatus::found) {
    s.has_peak = true;
    s.peak_phi_deg = s.peak.phi_deg;
    s.peak_eps_q = s.peak.eps_q;
    s.peak_sigma1 = s.peak.sigma1;
    s.peak_sigma2 = s.peak.sigma2;
  }

  s.dilatancy_from = b.dilatancy_from;
  s.dilatancy_to = b.dilatancy_to;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  std::int64_t m = 0;
  for (const auto& r : rows) {
    if (r.eps_q < b.dilatancy_from || r.eps_q > b.dilatancy_to) continue;
    sx += r.eps_q;
    sy += r.eps_p;
    sxx += r.eps_q * r.eps_q;
    sxy += r.eps_q * r.eps_p;
    ++m;
  }
  const double md = static_cast<double>(m);
  const double den = md * sxx - sx * sx;
  if (m >= 3 && den > 0) {
    const double slope = (md * sxy - sx * sy) / den;
    s.has_dilatancy = true;
    s.dilatancy_rows = m;
    s.psi_deg = std::asin(std::clamp(-slope, -1.0, 1.0)) * kDeg;
  }
  return s;
}

ProtocolRun make_biaxial(const scenes::SceneSpec& spec, int rank, int n_ranks) {
  TALUS_REQUIRE(biaxial_spec(spec).enabled && sample_spec(spec).enabled,
                "make_biaxial without [biaxial]");
  LoadedSample loaded = load_prepared_sample(
      spec, false,
      "the biaxial test needs a sample between walls (periodic = false): a periodic sample is "
      "for the simple shear test",
      rank, n_ranks);
  const prep::PreparedSample& sample = loaded.sample;
  const int wall_mat = loaded.wall_material;
  bodies::DiskStore& disks = loaded.disks;
  const Real area = loaded.area, mean_d = loaded.mean_d, r_min = loaded.r_min;
  const Real w = sample.x_right - sample.x_left;
  const Real h = sample.y_top - sample.y_floor;
  const auto& b = biaxial_spec(spec);
  // Default top-wall mass: one layer of disks along it.
  const Real top_mass = b.top_mass > 0 ? b.top_mass : sample.density * area * mean_d / h;
  // Force-driven along y during the confinement (the protocol sets p <L> every step).
  bodies::AxisDrive press;
  press.kind = bodies::AxisDrive::Kind::force;
  press.value = -b.pressure * w;
  std::vector<bodies::Wall> walls;
  walls.push_back(segment_wall("floor", sample.x_left - 0.5 * w, sample.x_right + 0.5 * w,
                               sample.y_floor, wall_mat));
  walls.push_back(segment_wall("top", sample.x_right + 0.5 * w, sample.x_left - 0.5 * w,
                               sample.y_top, wall_mat, bodies::AxisDrive{}, press, top_mass));
  ProtocolRun run;
  run.plan.simulation = std::make_unique<solver::Simulation>(
      std::move(disks), std::move(walls), scenes::law_table(spec), geometry::PeriodicBox{},
      scenes::step_settings(spec, r_min), scenes::nlgs_settings(spec.solver));
  run.plan.n_steps = step_cap(spec.solver);
  run.plan.output = spec.output;
  run.plan.parallel = spec.parallel;
  run.protocol = std::make_unique<BiaxialTest>(spec, sample);
  return run;
}

}  // namespace talus::protocols
