// The sample preparation and the biaxial compression test of thesis chapter 3
// (docs/model.md "Sample preparation" and "Biaxial test"; scene keys in docs/input.md).
//
// Preparation (`talus prepare`): geometric deposition of the [sample] disks between two
// lateral walls (prep/deposition.hpp), a top wall fixed at the top of the deposit, then a
// relaxation with frictionless, cohesionless contacts under a force p H on the right wall
// until static (rms disk speed and wall speed below static_velocity * sqrt(p / rho) for
// static_steps consecutive steps); then the membrane chains along both lateral walls are
// selected (prep/membrane.hpp), and the sample is written (prep/sample_file.hpp) with its
// packing fraction and coordination number.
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
#include "talus/protocols/protocol.hpp"
#include "talus/scenes/build.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// A run plan with its protocol.
struct ProtocolRun {
  scenes::RunPlan plan;  ///< n_steps is a cap (INT64_MAX when the scene sets none)
  std::unique_ptr<Protocol> protocol;
  std::string output_path;  ///< where the run's H5MD file goes ("" : the usual -o folder)
};

/// `talus prepare`: deposition and relaxation of spec.sample; writes the sample file at the
/// end. Every rank deposits the same sample (deterministic) and keeps its share of the disks.
ProtocolRun make_preparation(const scenes::SceneSpec& spec, int rank, int n_ranks);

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
BiaxialSummary summarize_biaxial(const std::vector<BiaxialRow>& rows, const scenes::BiaxialSpec& b);

}  // namespace talus::protocols
