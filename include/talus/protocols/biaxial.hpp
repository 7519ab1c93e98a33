// The biaxial compression test of thesis chapter 3 (docs/model.md "Biaxial test"; scene keys
// in docs/input.md), on a sample prepared by `talus prepare` (protocols/preparation.hpp) and
// loaded by protocols/prepared_sample.hpp.
//
// Test (`talus run` with [biaxial]): the prepared sample between a fixed floor and a top wall;
// the lateral walls are replaced by the membranes (chains of disks joined by membrane links,
// loaded by horizontal forces summing to p H, updated every step); cement bonds are created
// (laws with bond_strength > 0). Stage 1, confinement: p on the membranes and on the top wall
// until static. Stage 2, shear: the top wall moves down at a speed ramped from 0 to v_max over
// ramp_time, until eps1 reaches axial_strain. Observables every step, a summary at the end.
#pragma once

#include <memory>

#include "talus/analysis/peak.hpp"
#include "talus/io/scene_section.hpp"
#include "talus/protocols/protocol.hpp"
#include "talus/scenes/build.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// The biaxial compression test of thesis chapter 3 on a prepared sample.
struct BiaxialSpec final : scenes::ProtocolSection {
  bool enabled = false;     ///< true when the scene has [biaxial]
  Real pressure = 0;        ///< N/m^2 (N/m in 2D): p on the membranes and the top wall
  Real v_max = 0.25;        ///< m/s: top-wall speed (downwards) after the ramp
  Real ramp_time = 1.0;     ///< s: the speed grows linearly from 0 over this time
  Real axial_strain = 0.2;  ///< the test ends when eps1 reaches this
  /// sigma1 is the top-wall force averaged over this many steps (the force on a rigid wall
  /// driven at a velocity fluctuates strongly from step to step)
  std::int64_t average_steps = 200;
  Real top_mass = 0;  ///< kg/m; 0: the mass of one layer of disks along the top wall
  /// Membrane links (ropes between chain neighbours): a link's length is its gap at the start
  /// plus this * (r_i + r_j), so the chain can lengthen by up to this fraction and shorten
  /// freely; below about d_min / d_max, no disk can pass between two neighbours.
  Real membrane_stretch = 0.1;
  /// Each chain's end disks linked to the floor and the top wall (they slide and roll along
  /// it but cannot leave it, so no disk escapes between a chain and a wall) and not cemented.
  bool anchor_membranes = true;
  std::int64_t confine_max_steps = 20000;
  std::int64_t confine_min_steps = 100;
  Real static_velocity = 1e-4;     ///< end of confinement: speeds < this sqrt(p/rho) ...
  std::int64_t static_steps = 50;  ///< ... over this many consecutive steps
  /// Range of the residual state: fractions of the final eps_q when residual_relative
  /// (default [0.7, 1]: the last 30 % of the test), else eps_q values.
  Real residual_from = 0.7, residual_to = 1.0;
  bool residual_relative = true;
  /// eps_q range of the dilatancy fit at the start of shearing.
  Real dilatancy_from = 0.01, dilatancy_to = 0.05;
  /// The peak (analysis/peak.hpp): width of the centred eps_q window of the running mean of
  /// sigma1 and sigma2, ...
  Real peak_smoothing = 0.002;
  /// ... the eps_q range where the peak may lie (peak_to < 0: up to the residual window's start),
  Real peak_from = 0, peak_to = -1;
  /// ... and the least height of a peak above the residual angle (degrees).
  Real peak_drop = 2.0;
  std::string summary;  ///< summary JSON file name in the output folder ("": <stem>.summary.json)

  std::string resolved_toml() const override;
};

/// Reads and validates [biaxial] (registered in protocols/registry.cpp).
std::shared_ptr<scenes::ProtocolSection> read_biaxial_section(io::SectionReader& r,
                                                              const scenes::SceneSpec& scene);
/// The scene's [biaxial], or defaults (enabled = false) when it has none.
const BiaxialSpec& biaxial_spec(const scenes::SceneSpec& scene);

/// `talus run` with [biaxial]: reads the prepared sample (InputError if missing or made from
/// other [sample] settings) and builds the test.
ProtocolRun make_biaxial(const scenes::SceneSpec& spec, int rank, int n_ranks);

/// Results of a biaxial test, from its shear-stage history (pure; tested on synthetic data).
struct BiaxialSummary {
  /// The thesis's peak (analysis::find_peak): the maximum of the smoothed phi(eps_q) before
  /// the softening; has_peak is false when the test did not soften (peak_status says why).
  bool has_peak = false;
  Real peak_phi_deg = 0, peak_eps_q = 0, peak_sigma1 = 0, peak_sigma2 = 0;
  analysis::PeakResult peak;        ///< the whole result (status, windows, softening point)
  Real peak_from = 0, peak_to = 0;  ///< eps_q range searched
  /// The largest phi of a single row over the whole test (the former "peak"; on a small sample
  /// often a late fluctuation), with its row's values.
  bool has_max = false;
  Real max_phi_deg = 0, max_eps_q = 0, max_sigma1 = 0, max_sigma2 = 0;
  bool has_residual = false;
  Real residual_phi_deg = 0, residual_sigma1 = 0, residual_sigma2 = 0;
  Real residual_phi_std_deg = 0;            ///< standard deviation of phi over the window
  Real residual_from = 0, residual_to = 0;  ///< eps_q window used
  std::int64_t residual_rows = 0;
  bool has_dilatancy = false;
  Real psi_deg = 0;  ///< asin(-d eps_p / d eps_q): > 0 for dilation
  Real dilatancy_from = 0, dilatancy_to = 0;
  std::int64_t dilatancy_rows = 0;
};

/// One row of the shear stage.
struct BiaxialRow {
  Real eps_q = 0, eps_p = 0, sigma1 = 0, sigma2 = 0, phi_deg = 0;
  void checkpoint(core::Archive& ar) { ar(eps_q, eps_p, sigma1, sigma2, phi_deg); }
};

/// Residual: sigma1 and sigma2 averaged over the eps_q window [residual_from, residual_to]
/// (fractions of the last row's eps_q when relative), phi from the means. Peak:
/// analysis::find_peak with peak_smoothing, peak_drop, the residual angle and the eps_q range
/// peak_window (default [0, residual_from]). Max: the row of largest phi. Dilatancy:
/// least-squares slope of eps_p against eps_q over the dilatancy window.
BiaxialSummary summarize_biaxial(const std::vector<BiaxialRow>& rows, const BiaxialSpec& b);

}  // namespace talus::protocols
