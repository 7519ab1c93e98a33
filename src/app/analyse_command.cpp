// `talus analyse RUN.h5 [-o OUT.h5] [--frames last|all|K[,K...]] [--overwrite]`: an offline
// microstructure analysis of a run's output file (docs/output.md) with the estimators of
// talus::analysis (include/talus/analysis/). Serial, on one process: the run file is read
// through io::RunFile (include/talus/io/run_file.hpp), the output written with the HDF5 C API
// under "<out>.tmp" and renamed into place by h5::commit_temporary.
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
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "talus/analysis/contact_sample.hpp"
#include "talus/analysis/fabric.hpp"
#include "talus/analysis/pdf.hpp"
#include "talus/analysis/populations.hpp"
#include "talus/analysis/profile.hpp"
#include "talus/analysis/skeleton.hpp"
#include "talus/analysis/stress.hpp"
#include "talus/contacts/law_table.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/files.hpp"
#include "talus/core/log.hpp"
#include "talus/core/types.hpp"
#include "talus/h5/hdf5_file.hpp"
#include "talus/io/run_file.hpp"
#include "talus/io/run_layout.hpp"
#include "talus/parallel/environment.hpp"

namespace talus::app {

namespace {

struct AnalyseOptions {
  std::string input;            ///< the run's output file (RUN.h5)
  std::string output;           ///< -o; "" for "<input stem>.analysis.h5" next to the input
  std::string frames = "last";  ///< "last", "all" or a comma list of snapshot indices
  bool overwrite = false;       ///< replace an existing output file
};

namespace fs = std::filesystem;
using analysis::ContactSample;

constexpr Real kNaN = std::numeric_limits<Real>::quiet_NaN();
constexpr int kProfileBins = 20;

template <class... A>
std::string cat(const A&... a) {
  std::ostringstream os;
  os.precision(10);
  (os << ... << a);
  return os.str();
}

namespace L = io::layout;
/// NNNNNN: a contact snapshot's name, and that of its frame in the analysis file.
using io::layout::index_name;

// ---- the analysis file -----------------------------------------------------------------------

using h5::Id;
using h5::QuietErrors;

/// Serial writer of the analysis file.
class Output {
 public:
  explicit Output(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& what) const {
    std::string m = "cannot write ";
    m += what;
    m += " to ";
    m += path_;
    throw RuntimeError(m);
  }

  Id group(hid_t parent, const std::string& name) const {
    Id g(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (!g.ok()) fail(cat("group ", name));
    return g;
  }

  void attr_f64(hid_t obj, const char* name, double v) const {
    attr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v);
  }
  void attr_i64(hid_t obj, const char* name, std::int64_t v) const {
    attr(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &v);
  }
  void attr_str(hid_t obj, const char* name, const std::string& v) const {
    Id type = string_type(v.size());
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id a(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok()) fail(cat("attribute ", name));
    std::string padded = v;
    padded.resize(std::max<std::size_t>(v.size(), 1), '\0');
    if (H5Awrite(a.get(), type.get(), padded.data()) < 0) fail(cat("attribute ", name));
  }

  void f64(hid_t loc, const char* name, const std::vector<hsize_t>& dims,
           const double* data) const {
    dataset(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, dims, data);
  }
  void f64(hid_t loc, const char* name, const std::vector<double>& v) const {
    f64(loc, name, {v.size()}, v.data());
  }
  void i64(hid_t loc, const char* name, const std::vector<std::int64_t>& v) const {
    dataset(loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, {v.size()}, v.data());
  }
  void u8(hid_t loc, const char* name, const std::vector<std::uint8_t>& v) const {
    dataset(loc, name, H5T_STD_U8LE, H5T_NATIVE_UINT8, {v.size()}, v.data());
  }
  void strings(hid_t loc, const char* name, const std::vector<std::string>& v) const {
    std::size_t len = 1;
    for (const auto& s : v) len = std::max(len, s.size());
    std::string buf(len * v.size(), '\0');
    for (std::size_t k = 0; k < v.size(); ++k) std::copy(v[k].begin(), v[k].end(), &buf[k * len]);
    Id type = string_type(len);
    dataset(loc, name, type.get(), type.get(), {v.size()}, buf.data());
  }

 private:
  Id string_type(std::size_t size) const {
    Id t(H5Tcopy(H5T_C_S1), H5Tclose);
    if (!t.ok() || H5Tset_size(t.get(), std::max<std::size_t>(size, 1)) < 0 ||
        H5Tset_strpad(t.get(), H5T_STR_NULLPAD) < 0 || H5Tset_cset(t.get(), H5T_CSET_UTF8) < 0)
      fail("a string type");
    return t;
  }
  void attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, const void* v) const {
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id a(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok() || H5Awrite(a.get(), mem_type, v) < 0) fail(cat("attribute ", name));
  }
  void dataset(hid_t loc, const char* name, hid_t file_type, hid_t mem_type,
               const std::vector<hsize_t>& dims, const void* data) const {
    Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    Id d(H5Dcreate2(loc, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
         H5Dclose);
    if (!d.ok()) fail(cat("dataset ", name));
    hsize_t n = 1;
    for (hsize_t x : dims) n *= x;
    if (n > 0 && H5Dwrite(d.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
      fail(cat("dataset ", name));
  }

  std::string path_;
};

// ---- the run ---------------------------------------------------------------------------------

using Law = contacts::PairLaw;

/// What the analysis needs from the run's file, besides the per-frame data.
struct Run {
  std::int64_t n = 0;  ///< disks
  std::vector<Real> radius;
  std::vector<int> material;  ///< per disk
  std::vector<std::int64_t> frame_step;
  io::RunBox box;
  std::vector<std::string> walls;      ///< their group names
  io::RunLaws laws;                    ///< with the material names and the walls' materials
  std::vector<std::int64_t> obs_step;  ///< observables rows
  std::vector<io::ContactSnapshot> snapshots;
  /// periodic_walls: the floor and top walls' indices and mean initial y.
  bool periodic_walls = false;
  std::size_t floor = 0, top = 0;
  Real floor_y0 = 0, top_y0 = 0;
};

int find_name(const std::vector<std::string>& names, const std::string& n) {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == n) return static_cast<int>(k);
  return -1;
}

/// Mean y of the wall's initial points, if its geometry group is there.
std::optional<Real> wall_y0(const h5::Reader& in, const std::string& wall) {
  const std::string name = cat(L::wall_geometry(wall), "/", L::kWallPoints);
  if (!in.has(name)) return std::nullopt;
  const auto p = in.read_rows<double>(name, H5T_NATIVE_DOUBLE, {2});
  if (p.empty()) return std::nullopt;
  Real y = 0;
  for (std::size_t k = 0; k < p.size() / 2; ++k) y += p[2 * k + 1];
  return y / static_cast<Real>(p.size() / 2);
}

Run read_run(const io::RunFile& file) {
  const h5::Reader& in = file.reader();
  const std::string position = L::disk_series(L::kPosition, L::kValue);
  for (const std::string& name :
       {position, L::disk_series(L::kPosition, L::kStep), L::disk(L::kRadius),
        std::string(L::kContactFrames), std::string(L::kParameters)})
    in.require(name);
  Run run;
  run.radius = file.radii();
  run.n = static_cast<std::int64_t>(run.radius.size());
  if (run.n == 0) in.bad("it has no disks");
  const auto n = static_cast<hsize_t>(run.n);
  run.material = file.disk_materials(run.radius.size());
  if (run.material.size() != run.radius.size())
    in.bad(cat("'/", L::disk(L::kMaterial), "' and '/", L::disk(L::kRadius), "' differ in length"));
  run.frame_step = file.frame_steps();
  const auto pd = in.dims(position);
  if (pd.size() != 3 || pd[1] != n || pd[2] != 2 || pd[0] < run.frame_step.size())
    in.bad(cat("'/", position, "' is not [frames, N, 2]"));
  if (run.frame_step.empty()) in.bad("it has no particle frame");
  run.box = file.box();
  std::vector<std::string> materials = file.material_names();
  run.walls = file.wall_names();
  run.laws = file.laws(std::move(materials), run.walls);
  run.obs_step = file.observable_steps();

  // Contact snapshots, matched to the particle frames by step.
  run.snapshots = file.contact_snapshots(run.frame_step);
  if (run.snapshots.empty()) {
    std::string m = in.path;
    m += cat(": no contact snapshot in '/", L::kContactFrames,
             "' (the run wrote none: see output.frame_every and output.contacts_every)");
    throw InputError(m);
  }

  // Volume method.
  const int floor = find_name(run.walls, "floor"), top = find_name(run.walls, "top");
  if (run.box.periodic && floor >= 0 && top >= 0) {
    const auto yf = wall_y0(in, run.walls[static_cast<std::size_t>(floor)]);
    const auto yt = wall_y0(in, run.walls[static_cast<std::size_t>(top)]);
    if (yf && yt) {
      run.periodic_walls = true;
      run.floor = static_cast<std::size_t>(floor);
      run.top = static_cast<std::size_t>(top);
      run.floor_y0 = *yf;
      run.top_y0 = *yt;
    } else {
      log::warning(cat(in.path, ": the floor or top wall has no '/parameters/walls/<name>/points'",
                       "; the volume is the disks' bounding box"));
    }
  }
  return run;
}

/// Which snapshots to analyse (indices into run.snapshots).
std::vector<std::size_t> select(const Run& run, const std::string& spec, const std::string& path) {
  auto no_frame = [&](const io::ContactSnapshot& s) {
    std::string m = path;
    m += cat(": contact snapshot ", index_name(s.index), " (step ", s.step,
             ") has no particle frame of the same step");
    return InputError(m);
  };
  std::vector<std::size_t> out;
  if (spec == "last") {
    const io::ContactSnapshot& s = run.snapshots.back();
    if (!s.frame) throw no_frame(s);
    out.push_back(run.snapshots.size() - 1);
  } else if (spec == "all") {
    for (std::size_t k = 0; k < run.snapshots.size(); ++k) {
      if (run.snapshots[k].frame)
        out.push_back(k);
      else
        log::warning(cat(path, ": skipping contact snapshot ", index_name(run.snapshots[k].index),
                         " (step ", run.snapshots[k].step, "): no particle frame of that step"));
    }
    if (out.empty()) {
      std::string m = path;
      m += ": no contact snapshot has a particle frame of the same step";
      throw InputError(m);
    }
  } else {
    std::stringstream ss(spec);
    std::string item;
    while (std::getline(ss, item, ',')) {
      const std::int64_t k = std::stoll(item);  // syntax checked by parse_frames
      std::optional<std::size_t> found;
      for (std::size_t q = 0; q < run.snapshots.size(); ++q)
        if (run.snapshots[q].index == k) found = q;
      if (!found) {
        std::string m = path;
        m += cat(": no contact snapshot ", k, " (--frames); the file has ", run.snapshots.size(),
                 " snapshot", run.snapshots.size() == 1 ? "" : "s", ", ",
                 index_name(run.snapshots.front().index), " to ",
                 index_name(run.snapshots.back().index));
        throw InputError(m);
      }
      if (!run.snapshots[*found].frame) throw no_frame(run.snapshots[*found]);
      if (std::find(out.begin(), out.end(), *found) == out.end()) out.push_back(*found);
    }
  }
  return out;
}

/// Checks the --frames syntax: last, all, or a comma list of non-negative integers.
void parse_frames(const std::string& spec) {
  if (spec == "last" || spec == "all") return;
  bool ok = !spec.empty() && spec.back() != ',';
  std::stringstream ss(spec);
  std::string item;
  while (ok && std::getline(ss, item, ',')) {
    ok = !item.empty() && item.size() <= 12 &&
         item.find_first_not_of("0123456789") == std::string::npos;
  }
  if (!ok) {
    std::string m = "bad --frames '";
    m += spec;
    m += "': expected last, all or a comma list of contact snapshot indices (e.g. 0,3,7)";
    throw InputError(m);
  }
}

/// x - x_0 per disk at particle frame f; periodic: unwrapped over the consecutive frames.
class Displacement {
 public:
  Displacement(const h5::Reader& in, const Run& run) : in_(in), run_(run) {}

  std::vector<Real> at(std::size_t f) {
    const std::vector<hsize_t> inner{static_cast<hsize_t>(run_.n), 2};
    const std::string name = L::disk_series(L::kPosition, L::kValue);
    if (x0_.empty()) x0_ = xs(in_.read_row(name, 0, inner));
    if (!run_.box.periodic) {
      std::vector<Real> x = xs(in_.read_row(name, f, inner));
      for (std::size_t k = 0; k < x.size(); ++k) x[k] -= x0_[k];
      return x;
    }
    if (frame_ > f || acc_.empty()) {
      frame_ = 0;
      prev_ = x0_;
      acc_.assign(x0_.size(), 0.0);
    }
    while (frame_ < f) {
      ++frame_;
      const std::vector<Real> x = xs(in_.read_row(name, frame_, inner));
      for (std::size_t k = 0; k < x.size(); ++k) acc_[k] += run_.box.min_image(x[k] - prev_[k]);
      prev_ = x;
    }
    return acc_;
  }

 private:
  static std::vector<Real> xs(const std::vector<double>& xy) {
    std::vector<Real> x(xy.size() / 2);
    for (std::size_t k = 0; k < x.size(); ++k) x[k] = xy[2 * k];
    return x;
  }
  const h5::Reader& in_;
  const Run& run_;
  std::vector<Real> x0_, prev_, acc_;
  std::size_t frame_ = 0;
};

/// y of wall w (mean of its initial points + displacement at the observables row of `step`).
Real wall_y(const h5::Reader& in, const Run& run, std::size_t w, Real y0, std::int64_t step) {
  if (run.obs_step.empty()) return y0;
  std::size_t best = 0;
  for (std::size_t r = 1; r < run.obs_step.size(); ++r)
    if (std::llabs(run.obs_step[r] - step) < std::llabs(run.obs_step[best] - step)) best = r;
  const std::string name = L::wall_observable(run.walls[w], L::kWallPosition, L::kValue);
  if (!in.has(name)) return y0;
  const auto d = in.dims(name);
  if (d.empty() || best >= d[0]) return y0;  // rows not flushed
  return y0 + in.read_row(name, best, {2})[1];
}

void write_pdf(const Output& out, hid_t parent, const char* name,
               const std::vector<ContactSample>& contacts, analysis::Quantity q, Real& alpha,
               Real& beta) {
  analysis::SampleFilter filter;
  filter.quantity = q;
  analysis::MeanAccumulator mean(filter);
  for (const auto& c : contacts) mean.add(c);
  const Real m = mean.mean();
  const analysis::PdfBins bins = analysis::PdfBins::hybrid();
  analysis::PdfResult r;
  if (m > 0 && std::isfinite(m)) {
    r = analysis::compute_pdf(contacts, filter, bins);
  } else {
    const auto& e = bins.edges();
    r.edges = e;
    for (std::size_t k = 0; k + 1 < e.size(); ++k) r.centers.push_back(0.5 * (e[k] + e[k + 1]));
    r.density.assign(r.centers.size(), 0.0);
    r.counts.assign(r.centers.size(), 0);
    r.alpha = r.alpha_error = r.beta = r.beta_error = kNaN;
  }
  Id g = out.group(parent, name);
  out.f64(g.get(), "centers", r.centers);
  out.f64(g.get(), "density", r.density);
  out.i64(g.get(), "counts", r.counts);
  out.f64(g.get(), "edges", r.edges);
  out.attr_i64(g.get(), "total", r.total);
  out.attr_i64(g.get(), "below", r.below);
  out.attr_i64(g.get(), "above", r.above);
  out.attr_f64(g.get(), "mean", m);
  out.attr_f64(g.get(), "alpha", r.alpha);
  out.attr_f64(g.get(), "alpha_err", r.alpha_error);
  out.attr_f64(g.get(), "beta", r.beta);
  out.attr_f64(g.get(), "beta_err", r.beta_error);
  alpha = r.alpha;
  beta = r.beta;
}

struct Warnings {
  bool no_law = false, no_wall_material = false;
};

/// Analyses one snapshot and writes frames/NNNNNN; prints its line.
void analyse_snapshot(const h5::Reader& in, const Run& run, const io::ContactSnapshot& snap,
                      Displacement& disp, const Output& out, hid_t frames, Warnings& warned) {
  const std::size_t f = *snap.frame;
  const auto n = static_cast<std::size_t>(run.n);
  const std::vector<hsize_t> inner{n, 2};
  const auto pos = in.read_row(L::disk_series(L::kPosition, L::kValue), f, inner);
  std::vector<double> vel(2 * n, 0.0);
  if (const std::string velocity = L::disk_series(L::kVelocity, L::kValue); in.has(velocity))
    vel = in.read_row(velocity, f, inner);

  // Contacts.
  const std::string& g = snap.group;
  namespace C = L::contact;
  const auto field = [&](const char* name) { return cat(g, "/", name); };
  const auto bi = in.read_rows<std::int64_t>(field(C::kBodyI), H5T_NATIVE_INT64);
  const auto bj = in.read_rows<std::int64_t>(field(C::kBodyJ), H5T_NATIVE_INT64);
  const auto normal = in.read_rows<double>(field(C::kNormal), H5T_NATIVE_DOUBLE, {2});
  // A snapshot with a force window (output.contacts_average): every measure takes the
  // contacts' mean forces over the window, not the impulses of the snapshot's one step.
  const bool windowed = in.has(field(C::kForceMean));
  const std::int64_t window_steps = windowed ? in.attr_i64(g, L::kWindowStepsAttribute) : 1;
  const auto force =
      in.read_rows<double>(field(windowed ? C::kForceMean : C::kForce), H5T_NATIVE_DOUBLE, {2});
  const auto moment =
      in.read_rows<double>(field(windowed ? C::kMomentMean : C::kMoment), H5T_NATIVE_DOUBLE);
  const auto gap = in.read_rows<double>(field(C::kGap), H5T_NATIVE_DOUBLE);
  const std::size_t m = bi.size();
  if (bj.size() != m || normal.size() != 2 * m || force.size() != 2 * m || moment.size() != m ||
      gap.size() != m)
    in.bad(cat("the datasets of '/", g, "' differ in length"));
  std::vector<ContactSample> contacts(m);
  for (std::size_t c = 0; c < m; ++c) {
    if (bi[c] < 0 || bi[c] >= run.n)
      in.bad(cat("'/", field(C::kBodyI), "' has a bad disk id ", bi[c]));
    const auto i = static_cast<std::size_t>(bi[c]);
    // The same sample as the protocols' on-the-fly analyses build from the solver's contact.
    analysis::ContactRecord rec;
    rec.i = bi[c];
    rec.j = bj[c];
    rec.wall = bj[c] < 0;
    rec.normal = Vec2(normal[2 * c], normal[2 * c + 1]);
    rec.gap = gap[c];
    rec.radius_i = run.radius[i];
    rec.force = Vec2(force[2 * c], force[2 * c + 1]);
    rec.moment = moment[c];
    int mat_j = -1;
    if (rec.wall) {
      const auto w = static_cast<std::size_t>(-1 - bj[c]);
      if (w < run.laws.wall_material.size()) mat_j = run.laws.wall_material[w];
      if (mat_j < 0 && !warned.no_wall_material) {
        warned.no_wall_material = true;
        log::warning(cat(in.path, ": the material of wall ", w,
                         " is unknown; its contacts get mu_s = mu_r = 0"));
      }
    } else {
      if (bj[c] >= run.n) in.bad(cat("'/", field(C::kBodyJ), "' has a bad disk id ", bj[c]));
      const auto j = static_cast<std::size_t>(bj[c]);
      rec.radius_j = run.radius[j];
      mat_j = run.material[j];
    }
    if (const Law* law = run.laws.law(run.material[i], mat_j)) {
      rec.mu_s = law->friction;
      rec.mu_r = law->rolling_friction;
    } else if (mat_j >= 0 && run.laws.any && !warned.no_law) {
      warned.no_law = true;
      log::warning(cat(in.path, ": no law for the materials ", run.material[i], " and ", mat_j,
                       " in the scene; their contacts get mu_s = mu_r = 0"));
    }
    contacts[c] = analysis::make_contact_sample(rec);
  }

  // Volume and the profile's y range.
  Real volume = 0, y_lo = 0, y_hi = 0;
  if (run.periodic_walls) {
    y_lo = wall_y(in, run, run.floor, run.floor_y0, snap.step);
    y_hi = wall_y(in, run, run.top, run.top_y0, snap.step);
    volume = run.box.period * (y_hi - y_lo);
    if (!(volume > 0))
      in.bad(cat("the top wall is not above the floor at step ", snap.step, " (y ", y_hi,
                 " <= ", y_lo, ")"));
  } else {
    Real x_lo = std::numeric_limits<Real>::infinity(), x_hi = -x_lo;
    y_lo = x_lo;
    y_hi = x_hi;
    for (std::size_t k = 0; k < n; ++k) {
      const Real r = run.radius[k];
      x_lo = std::min(x_lo, pos[2 * k] - r);
      x_hi = std::max(x_hi, pos[2 * k] + r);
      y_lo = std::min(y_lo, pos[2 * k + 1] - r);
      y_hi = std::max(y_hi, pos[2 * k + 1] + r);
    }
    volume = (x_hi - x_lo) * (y_hi - y_lo);
    if (!(volume > 0) || !std::isfinite(volume))
      in.bad(cat("the disks' bounding box at step ", snap.step, " has no area"));
  }

  // Estimators.
  analysis::StressAccumulator stress_acc(analysis::WallPolicy::include);
  analysis::PopulationAccumulator pop_acc{analysis::PopulationSettings{}};
  for (const auto& c : contacts) {
    stress_acc.add(c);
    pop_acc.add(c);
  }
  const analysis::Stress st = stress_acc.result(volume);
  const analysis::PopulationResult po = pop_acc.result(volume);
  const analysis::SkeletonResult sk = analysis::compute_skeleton(run.radius, contacts, volume);
  bool any_force = false;
  Real sum_fn = 0;
  std::int64_t n_fn = 0;
  for (const auto& c : contacts)
    if (analysis::force_carrying(c)) {
      any_force = true;
      sum_fn += c.fn;
      ++n_fn;
    }
  analysis::FabricResult fa;
  const analysis::FabricSettings fabric_settings{};
  if (any_force) {
    fa = analysis::compute_fabric(contacts, fabric_settings);
  } else {
    // No force: the empty accumulator's result (NaN fabrics, empty classes and networks);
    // the major stress direction of a zero stress is undefined too.
    fa = analysis::FabricAccumulator(1, fabric_settings).result();
    fa.stress_angle = kNaN;
  }
  const Real mean_fn = n_fn > 0 ? sum_fn / static_cast<Real>(n_fn) : kNaN;

  const std::vector<Real> dx = disp.at(f);
  analysis::ProfileAccumulator prof_v(y_lo, y_hi, kProfileBins);
  analysis::ProfileAccumulator prof_d(y_lo, y_hi, kProfileBins);
  for (std::size_t k = 0; k < n; ++k) {
    const Real w = kPi * run.radius[k] * run.radius[k];
    prof_v.add(pos[2 * k + 1], vel[2 * k], w);
    prof_d.add(pos[2 * k + 1], dx[k], w);
  }
  const analysis::ProfileResult pv = prof_v.result();
  const analysis::ProfileResult pd = prof_d.result();

  // Output.
  Id fg = out.group(frames, index_name(snap.index));
  out.attr_i64(fg.get(), "step", snap.step);
  out.attr_f64(fg.get(), "time", snap.time);
  out.attr_f64(fg.get(), "volume", volume);
  out.attr_i64(fg.get(), "n_disks", run.n);
  out.attr_i64(fg.get(), "n_contacts", static_cast<std::int64_t>(m));
  out.attr_i64(fg.get(), "force_window_steps", window_steps);
  {
    Id sg = out.group(fg.get(), "stress");
    const double sigma[4] = {st.sigma(0, 0), st.sigma(0, 1), st.sigma(1, 0), st.sigma(1, 1)};
    out.f64(sg.get(), "sigma", {2, 2}, sigma);
    out.attr_f64(sg.get(), "p", st.p);
    out.attr_f64(sg.get(), "q", st.q);
    out.attr_f64(sg.get(), "mu_star", st.mu_star);
    out.attr_f64(sg.get(), "sigma1", st.sigma1);
    out.attr_f64(sg.get(), "sigma2", st.sigma2);
    out.attr_f64(sg.get(), "angle", st.angle);
  }
  {
    Id pg = out.group(fg.get(), "populations");
    std::vector<std::string> names;
    std::vector<std::int64_t> count;
    std::vector<double> fraction, mu;
    for (int p = 0; p < analysis::kPopulationCount; ++p) {
      const auto pop = static_cast<analysis::Population>(p);
      names.push_back(analysis::population_name(pop));
      count.push_back(po[pop].count);
      fraction.push_back(po[pop].fraction);
      mu.push_back(po[pop].mu_star);
    }
    out.strings(pg.get(), "names", names);
    out.i64(pg.get(), "count", count);
    out.f64(pg.get(), "fraction", fraction);
    out.f64(pg.get(), "mu_star", mu);
    out.attr_f64(pg.get(), "mu_star_other", po.other.mu_star);
    out.attr_f64(pg.get(), "k", po.k);
    out.attr_i64(pg.get(), "force_carrying", po.force_carrying);
  }
  {
    Id kg = out.group(fg.get(), "skeleton");
    out.attr_f64(kg.get(), "z", sk.z);
    out.attr_f64(kg.get(), "z_skeleton", sk.z_skeleton);
    out.attr_f64(kg.get(), "floating_fraction", sk.floating_fraction);
    out.attr_f64(kg.get(), "nu", sk.nu);
    out.attr_f64(kg.get(), "nu_skeleton", sk.nu_skeleton);
    out.u8(kg.get(), "mask", sk.in_skeleton);
  }
  Real alpha = kNaN, beta = kNaN;
  {
    Id pg = out.group(fg.get(), "pdf");
    write_pdf(out, pg.get(), "fn", contacts, analysis::Quantity::normal_force, alpha, beta);
    Real a2 = 0, b2 = 0;
    write_pdf(out, pg.get(), "ft", contacts, analysis::Quantity::tangential_force, a2, b2);
    write_pdf(out, pg.get(), "moment", contacts, analysis::Quantity::moment, a2, b2);
  }
  {
    Id ag = out.group(fg.get(), "fabric");
    out.attr_f64(ag.get(), "a", fa.a);
    out.attr_f64(ag.get(), "theta", fa.theta);
    out.attr_f64(ag.get(), "xi0", fa.xi0);
    out.attr_f64(ag.get(), "stress_angle", fa.stress_angle);
    out.attr_f64(ag.get(), "mean_fn", mean_fn);
    std::vector<double> lower, upper, xi, fraction, a_prime, mu;
    std::vector<std::int64_t> count;
    for (const auto& cl : fa.classes) {
      lower.push_back(cl.lower);
      upper.push_back(cl.upper);
      xi.push_back(cl.xi_mean);
      fraction.push_back(cl.fraction);
      a_prime.push_back(cl.a_prime);
      mu.push_back(cl.mu_star);
      count.push_back(cl.count);
    }
    out.f64(ag.get(), "class_lower", lower);
    out.f64(ag.get(), "class_upper", upper);
    out.f64(ag.get(), "class_xi", xi);
    out.f64(ag.get(), "class_fraction", fraction);
    out.i64(ag.get(), "class_count", count);
    out.f64(ag.get(), "a_prime", a_prime);
    out.f64(ag.get(), "mu_star", mu);
    out.f64(ag.get(), "orientation_edges", fa.orientation_edges);
    out.attr_f64(ag.get(), "network_split", fabric_settings.network_split);
    const std::pair<const char*, const analysis::FabricNetwork*> networks[] = {
        {"strong", &fa.strong}, {"weak", &fa.weak}};
    for (const auto& [name, net] : networks) {
      Id ng = out.group(ag.get(), name);
      out.attr_i64(ng.get(), "count", net->count);
      out.attr_f64(ng.get(), "a", net->a);
      out.attr_f64(ng.get(), "theta", net->theta);
      out.f64(ng.get(), "orientation", net->orientation);
    }
  }
  {
    Id rg = out.group(fg.get(), "profile");
    out.f64(rg.get(), "y", pv.centers);
    out.f64(rg.get(), "vx_mean", pv.mean);
    out.f64(rg.get(), "dx_mean", pd.mean);
    out.i64(rg.get(), "count", pv.counts);
    out.attr_f64(rg.get(), "y_min", y_lo);
    out.attr_f64(rg.get(), "y_max", y_hi);
  }

  std::printf(
      "frame %s  step %lld  mu* %.5g  k %.4g  Z %.4g  nu' %.4g  a %.4g  xi0 %.4g  alpha %.4g  "
      "beta %.4g\n",
      index_name(snap.index).c_str(), static_cast<long long>(snap.step), st.mu_star, po.k, sk.z,
      sk.nu_skeleton, fa.a, fa.xi0, alpha, beta);
  std::fflush(stdout);
}

std::string default_output(const std::string& input) {
  const fs::path p(input);
  std::string name = p.stem().string();
  name += ".analysis.h5";
  return (p.parent_path() / name).string();
}

int analyse(const AnalyseOptions& options) {
  parse_frames(options.frames);
  const std::string& path = options.input;
  if (path.empty()) throw InputError("analyse needs a run's output file (RUN.h5)");
  QuietErrors quiet;
  const io::RunFile file(path);
  const std::string out_path = options.output.empty() ? default_output(path) : options.output;
  std::error_code ec;
  if (fs::exists(out_path, ec)) {
    if (fs::equivalent(out_path, path, ec)) {
      std::string m = out_path;
      m += ": the output file is the input file";
      throw InputError(m);
    }
    if (!options.overwrite) {
      std::string m = out_path;
      m += " exists (use --overwrite to replace it)";
      throw InputError(m);
    }
  }

  const h5::Reader& in = file.reader();
  const Run run = read_run(file);
  const std::vector<std::size_t> chosen = select(run, options.frames, path);
  log::info(cat("analysing ", chosen.size(), " contact snapshot", chosen.size() == 1 ? "" : "s",
                " of ", path, " (", run.n, " disks, volume: ",
                run.periodic_walls ? "period x wall gap" : "bounding box of the disks", ")"));

  const std::string tmp = h5::temporary_path(out_path);
  core::create_parent_folder(out_path);
  try {
    Id of(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!of.ok()) {
      std::string m = "cannot create ";
      m += tmp;
      throw RuntimeError(m);
    }
    const Output out(tmp);
    out.attr_str(of.get(), "source", path);
    out.attr_str(of.get(), "talus_version", talus::version_string());
    out.attr_str(of.get(), "volume_method", run.periodic_walls ? "periodic_walls" : "bounding_box");
    Id frames = out.group(of.get(), "frames");
    Displacement disp(in, run);
    Warnings warned;
    for (std::size_t k : chosen)
      analyse_snapshot(in, run, run.snapshots[k], disp, out, frames.get(), warned);
    frames.close();
    if (H5Fflush(of.get(), H5F_SCOPE_GLOBAL) < 0 || !of.close()) out.fail("the data");
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  h5::commit_temporary(tmp, out_path);
  std::printf("wrote %s\n", out_path.c_str());
  std::fflush(stdout);
  return 0;
}

/// Analyses the file and writes the results; prints one line per frame and the output path
/// to stdout. Returns the exit status: 0 ok, 2 bad input (missing file, not a talus output,
/// no contact snapshot, bad --frames, existing output without `overwrite`), 1 I/O failure.
/// Messages (naming the file) go to the log. Serial: call on one process.
int analyse_file(const AnalyseOptions& options) {
  try {
    return analyse(options);
  } catch (const InputError& e) {
    log::error(e.what());
    return 2;
  } catch (const std::exception& e) {
    log::error(e.what());
    return 1;
  }
}

}  // namespace

/// `talus analyse`: serial, on rank 0 only (other ranks of an MPI job return 0 at once).
void add_analyse_command(CLI::App& talus, Command& chosen) {
  auto options = std::make_shared<AnalyseOptions>();
  CLI::App* c = talus.add_subcommand(
      "analyse",
      "Microstructure analysis of a run's contact snapshots (stress, populations, skeleton, "
      "force PDFs, fabric, profiles; docs/output.md). Serial: under mpiexec, rank 0 works.");
  c->alias("analyze");
  c->add_option("RUN.h5", options->input, "a run's output file")->required()->type_name("");
  c->add_option("-o,--output", options->output,
                "the analysis file (default: <RUN stem>.analysis.h5 next to RUN.h5)")
      ->type_name("OUT.h5")
      ->default_str("");
  c->add_option("--frames", options->frames,
                "last, all, or a comma list of contact snapshot indices (the NNNNNN of "
                "contacts/frames/NNNNNN)")
      ->type_name("last|all|K[,K...]");
  c->add_flag("--overwrite", options->overwrite,
              "replace an existing output file (default: refuse)");
  add_quiet_flag(*c);
  c->callback([&chosen, options] {
    chosen.needs_mpi = true;
    chosen.handles_signals = false;
    chosen.run = [options](parallel::Comm comm) {
      return parallel::rank(comm) == 0 ? analyse_file(*options) : 0;
    };
  });
}

}  // namespace talus::app
