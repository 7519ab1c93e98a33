// `talus analyse RUN.h5 [-o OUT.h5] [--frames last|all|K[,K...]] [--overwrite]`: an offline
// microstructure analysis of a run's output file (docs/output.md) with the estimators of
// talus::analysis (include/talus/analysis/). Serial: the HDF5 C API on one process (the
// input opened read-only, the output written through "<out>.tmp" renamed into place).
//
// Frames. Each contact snapshot `contacts/frames/NNNNNN` (attributes step, time) is matched
// to the particle frame with the same step (`particles/disks/position/step`): positions and
// velocities come from that frame. `--frames last` (default) analyses the last snapshot,
// `all` every snapshot (snapshots without a particle frame of their step are skipped with a
// warning), `K[,K...]` the snapshots with these indices NNNNNN (each must exist and have a
// particle frame).
//
// Contact samples (analysis::ContactSample), one per contact row, built by
// analysis::make_contact_sample (the builder the protocols' on-the-fly analyses use too) from:
//  - i = body_i, j = body_j; a wall contact when body_j < 0 (wall w = -1 - body_j);
//  - n = normal (from j to i), gap = gap (the start-of-step geometry the force was computed
//    on), the radii of the disks, force (the force on i) and moment (N); ut = ur = 0 (the
//    estimators do not use them); so fn = force . n, ft = force . t (t = (n_y, -n_x));
//  - branch l (analysis::contact_branch): disk-disk, (r_i + r_j + gap) n = x_i - x_j at the
//    start of the step (minimum image); disk-wall, (r_i + gap/2) n = x_i - point, from the
//    stored contact point (the middle of the gap on the line of centres) to the centre of i, as
//    the Love-Weber sum of the disks inside V wants (stress.hpp);
//  - lever = r_i + r_j (disk-disk) or r_i (wall);
//  - mu_s, mu_r = friction, rolling_friction of the law of the pair of materials, read from
//    the [[laws]] of the resolved scene text `parameters/scene` (toml++; a missing key is 0),
//    with the material names of the `parameters` attribute `materials`, the disks' ids in
//    `particles/disks/material` and the walls' in the attribute `material` of
//    `parameters/walls/<name>` (or, when that group is missing, the material named by the
//    scene's [[walls]] entry of the same index). A pair without a law gets 0 and a warning.
//
// Volume V (m^2) of a frame:
//  - `periodic_walls`: when the box is periodic along x and walls named "floor" and "top"
//    exist: period * (y_top - y_floor), y of a wall = the mean y of its initial points
//    (parameters/walls/<name>/points) plus its displacement
//    (observables/walls/<name>/position/value) at the observables row of the frame's step (the
//    nearest step when no row has it; no displacement when there is no row);
//  - `bounding_box` otherwise: the area of the bounding box of the disks, [min(x - r),
//    max(x + r)] x [min(y - r), max(y + r)].
// The method is the root attribute `volume_method`.
//
// Estimators per frame (every one with walls included, default settings):
// StressAccumulator, PopulationAccumulator, compute_skeleton, compute_pdf of fn, |ft| and |M|
// (PdfBins::hybrid), compute_fabric (default force classes), and ProfileAccumulator over 20
// bins of y spanning the volume's y range ([y_floor, y_top) or the bounding box's), weighted by
// the disk area pi r^2, of v_x and of the displacement x - x_0 from the first particle frame
// (periodic: unwrapped by summing the minimum-image increments between consecutive particle
// frames, which assumes that no disk moves by more than half the period between two frames).
// When <x> is not > 0 (no force-carrying contact; |M| with no rolling resistance) the PDF of x
// has zero counts and density and NaN fits; with no force-carrying contact the fabric's
// attributes and class values are NaN (class counts 0).
//
// Output (default: next to the input, "<input stem>.analysis.h5"; an existing file is refused
// unless `overwrite`):
//   /                      attributes source, talus_version, volume_method (strings)
//   frames/NNNNNN          (NNNNNN = snapshot index) attributes step (int64), time, volume
//                          (float64), n_disks, n_contacts (int64)
//     stress               dataset sigma [2,2] (row = force component); attributes p, q,
//                          mu_star, sigma1, sigma2, angle
//     populations          datasets names [4] (strings "s-nr", "ns-r", "s-r", "ns-nr"),
//                          count [4] int64, fraction [4], mu_star [4]; attributes
//                          mu_star_other, k, force_carrying (int64)
//     skeleton             attributes z, z_skeleton, floating_fraction, nu, nu_skeleton;
//                          dataset mask [N] uint8 (1 in the skeleton)
//     pdf/fn, pdf/ft, pdf/moment
//                          datasets centers, density [nb] float64, counts [nb] int64;
//                          attributes mean, alpha, alpha_err, beta, beta_err
//     fabric               attributes a, theta, xi0, stress_angle, mean_fn; datasets
//                          class_lower, class_upper (inf for the last), class_xi,
//                          class_fraction, a_prime, mu_star [13] float64, class_count [13] int64
//     profile              datasets y (bin centres), vx_mean, dx_mean [20] float64, count [20]
//                          int64; attributes y_min, y_max
// Strings are fixed-length UTF-8, null-padded.
#pragma once

#include <string>

namespace talus::io {

struct AnalyseOptions {
  std::string input;            ///< the run's output file (RUN.h5)
  std::string output;           ///< -o; "" for "<input stem>.analysis.h5" next to the input
  std::string frames = "last";  ///< "last", "all" or a comma list of snapshot indices
  bool overwrite = false;       ///< replace an existing output file
};

/// Analyses the file and writes the results; prints one line per frame and the output path
/// to stdout. Returns the exit status: 0 ok, 2 bad input (missing file, not a talus output,
/// no contact snapshot, bad --frames, existing output without `overwrite`), 1 I/O failure.
/// Messages (naming the file) go to the log. Serial: call on one process.
int analyse_file(const AnalyseOptions& options);

}  // namespace talus::io
