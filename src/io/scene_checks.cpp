// Geometric checks of a scene and the TOML emitter of a resolved scene (see scene_checks.hpp).
#include "scene_checks.hpp"

#include "talus/io/scene_reader.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <unordered_map>

#include "talus/laws/registry.hpp"

namespace talus::io::detail {

std::string format_real(Real v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  std::string s(buf, res.ptr);
  if (std::isfinite(v) && s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

namespace {

/// Collects diagnostics of one kind, listing at most kMaxListed of them.
class Capped {
 public:
  Capped(std::vector<Diagnostic>& out, std::string what) : out_(out), what_(std::move(what)) {}
  void add(Diagnostic d) {
    if (count_++ < kMaxListed) out_.push_back(std::move(d));
  }
  ~Capped() {
    if (count_ > kMaxListed) {
      out_.push_back(Diagnostic{
          "", 0, "", "... and " + std::to_string(count_ - kMaxListed) + " more " + what_});
    }
  }
  Capped(const Capped&) = delete;
  Capped& operator=(const Capped&) = delete;

 private:
  std::vector<Diagnostic>& out_;
  std::string what_;
  int count_ = 0;
};

std::string describe(const DiskRef& d) {
  std::ostringstream os;
  os << "disk at (" << format_real(d.position.x()) << ", " << format_real(d.position.y())
     << ") with radius " << format_real(d.radius);
  return os.str();
}

std::string where(const DiskRef& d) {
  std::string s = d.key;
  if (!d.file.empty()) {
    s += " (";
    s += d.file;
    if (d.line > 0) {
      s += ':';
      s += std::to_string(d.line);
    }
    s += ')';
  }
  return s;
}

Diagnostic at(const DiskRef& d, std::string message) {
  return Diagnostic{d.file, d.line, d.key, std::move(message)};
}

Real segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const Real len2 = ab.squaredNorm();
  const Real s = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, Real(0), Real(1)) : Real(0);
  return (p - (a + s * ab)).norm();
}

void check_overlaps(const scenes::SceneSpec& spec, const std::vector<DiskRef>& disks,
                    std::vector<Diagnostic>& out) {
  if (disks.size() < 2) return;
  Real r_max = 0;
  for (const DiskRef& d : disks) r_max = std::max(r_max, d.radius);
  if (!(r_max > 0)) return;
  const Real h = 2 * r_max;  // two disks that overlap are in neighbouring cells
  const bool periodic = spec.periodic.enabled;
  const Real x0 = spec.periodic.x_min;
  const Real period = spec.periodic.x_max - spec.periodic.x_min;
  std::int64_t ncx = 1;
  if (periodic) {
    ncx = static_cast<std::int64_t>(std::floor(period / h));
    if (ncx < 3) ncx = 1;  // one column: every pair of a row of cells is compared
  }
  const Real hx = periodic ? period / static_cast<Real>(ncx) : h;
  auto cell_x = [&](Real x) -> std::int64_t {
    if (periodic) {
      Real u = std::fmod(x - x0, period);
      if (u < 0) u += period;
      return std::clamp<std::int64_t>(static_cast<std::int64_t>(u / hx), 0, ncx - 1);
    }
    return static_cast<std::int64_t>(std::floor(std::clamp(x / h, -1e15, 1e15)));
  };
  auto cell_y = [&](Real y) -> std::int64_t {
    return static_cast<std::int64_t>(std::floor(std::clamp(y / h, -1e15, 1e15)));
  };
  struct CellKey {
    std::int64_t x, y;
    bool operator==(const CellKey&) const = default;
  };
  struct CellHash {
    std::size_t operator()(const CellKey& k) const {
      // Unsigned: a cell index of up to 1e15 times the factor wraps (no signed overflow).
      return std::hash<std::uint64_t>()(static_cast<std::uint64_t>(k.x) * 73856093ULL ^
                                        static_cast<std::uint64_t>(k.y) * 19349663ULL);
    }
  };
  std::unordered_map<CellKey, std::vector<std::size_t>, CellHash> cells;
  cells.reserve(disks.size());
  for (std::size_t i = 0; i < disks.size(); ++i) {
    cells[{cell_x(disks[i].position.x()), cell_y(disks[i].position.y())}].push_back(i);
  }
  Capped report(out, "overlapping pairs of disks");
  for (std::size_t i = 0; i < disks.size(); ++i) {
    const DiskRef& a = disks[i];
    const std::int64_t cx = cell_x(a.position.x()), cy = cell_y(a.position.y());
    std::vector<std::int64_t> columns;
    if (periodic && ncx == 1) {
      columns = {0};
    } else if (periodic) {
      columns = {(cx + ncx - 1) % ncx, cx, (cx + 1) % ncx};
    } else {
      columns = {cx - 1, cx, cx + 1};
    }
    for (std::int64_t ix : columns) {
      for (std::int64_t iy = cy - 1; iy <= cy + 1; ++iy) {
        const auto it = cells.find({ix, iy});
        if (it == cells.end()) continue;
        for (std::size_t j : it->second) {
          if (j <= i) continue;
          const DiskRef& b = disks[j];
          Vec2 d = a.position - b.position;
          if (periodic) d.x() -= period * std::round(d.x() / period);
          const Real sum = a.radius + b.radius;
          const Real dist = d.norm();
          const Real accepted =
              std::max(kOverlapTolerance * sum,
                       std::min(a.max_overlap, b.max_overlap) * std::min(a.radius, b.radius));
          if (dist < sum - accepted) {
            // j > i: b comes later in the scene, the message is put there.
            report.add(at(b, describe(b) + " overlaps the " + describe(a) + " of " + where(a) +
                                 " by " + format_real(sum - dist) + " m"));
          }
        }
      }
    }
  }
}

}  // namespace

void check_geometry(const scenes::SceneSpec& spec, const std::vector<DiskRef>& disks,
                    std::vector<Diagnostic>& out) {
  using scenes::WallSpec;
  const std::string& scene = spec.source_file;
  // Periodic range.
  if (spec.periodic.enabled) {
    const Real x0 = spec.periodic.x_min, x1 = spec.periodic.x_max;
    Capped report(out, "disks outside the periodic range");
    for (const DiskRef& d : disks) {
      if (!(d.position.x() >= x0 && d.position.x() < x1)) {
        report.add(at(d, describe(d) + " has its centre outside the periodic range [" +
                             format_real(x0) + ", " + format_real(x1) + ")"));
      }
    }
    for (std::size_t g = 0; g < spec.disk_generators.size(); ++g) {
      const auto& gen = spec.disk_generators[g];
      if (gen.x_min < x0 || gen.x_max > x1) {
        out.push_back(Diagnostic{scene, gen.line, "generate." + std::to_string(g) + ".box",
                                 "the box's x range [" + format_real(gen.x_min) + ", " +
                                     format_real(gen.x_max) + "] leaves the periodic range [" +
                                     format_real(x0) + ", " + format_real(x1) + ")"});
      }
    }
  }
  // Walls.
  bool have_box = false;
  Vec2 lo = Vec2::Constant(std::numeric_limits<Real>::infinity());
  Vec2 hi = -lo;
  for (const WallSpec& w : spec.walls) {
    if (w.shape == WallSpec::Shape::line) continue;
    for (const Vec2& p : w.points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      have_box = true;
    }
  }
  {
    Capped report(out, "disks in contact with walls or outside them");
    for (const DiskRef& d : disks) {
      for (const WallSpec& w : spec.walls) {
        const Real tol = std::max(kOverlapTolerance, d.max_overlap) * d.radius;
        if (w.shape == WallSpec::Shape::line) {
          if (w.points.size() != 1) continue;
          const Real dist = (d.position - w.points[0]).dot(w.normal);
          if (dist < 0) {
            report.add(at(d, describe(d) + " is on the wrong side of line wall '" + w.name +
                                 "' (distance along its normal " + format_real(dist) + ")"));
          } else if (dist < d.radius - tol) {
            report.add(at(d, describe(d) + " overlaps line wall '" + w.name + "' (distance " +
                                 format_real(dist) + " < radius)"));
          }
        } else {
          for (std::size_t k = 0; k + 1 < w.points.size(); ++k) {
            const Real dist = segment_distance(d.position, w.points[k], w.points[k + 1]);
            if (dist < d.radius - tol) {
              report.add(at(d, describe(d) + " crosses wall '" + w.name + "' (segment " +
                                   std::to_string(k) + ", distance " + format_real(dist) +
                                   " < radius)"));
              break;
            }
          }
        }
      }
      if (have_box && (d.position.x() < lo.x() || d.position.x() > hi.x() ||
                       d.position.y() < lo.y() || d.position.y() > hi.y())) {
        report.add(at(d, describe(d) + " has its centre outside the bounding box of the walls [" +
                             format_real(lo.x()) + ", " + format_real(hi.x()) + "] x [" +
                             format_real(lo.y()) + ", " + format_real(hi.y()) + "]"));
      }
    }
  }
  for (std::size_t g = 0; g < spec.disk_generators.size(); ++g) {
    const auto& gen = spec.disk_generators[g];
    const std::string key = "generate." + std::to_string(g) + ".box";
    const Real eps = 1e-9 * (1 + (hi - lo).cwiseAbs().maxCoeff());
    if (have_box && (gen.x_min < lo.x() - eps || gen.x_max > hi.x() + eps ||
                     gen.y_min < lo.y() - eps || gen.y_max > hi.y() + eps)) {
      out.push_back(Diagnostic{scene, gen.line, key,
                               "the box leaves the bounding box of the walls [" +
                                   format_real(lo.x()) + ", " + format_real(hi.x()) + "] x [" +
                                   format_real(lo.y()) + ", " + format_real(hi.y()) + "]"});
    }
    for (const WallSpec& w : spec.walls) {
      if (w.shape != WallSpec::Shape::line || w.points.size() != 1) continue;
      const Vec2 corners[4] = {{gen.x_min, gen.y_min},
                               {gen.x_max, gen.y_min},
                               {gen.x_min, gen.y_max},
                               {gen.x_max, gen.y_max}};
      for (const Vec2& c : corners) {
        if ((c - w.points[0]).dot(w.normal) < -1e-9 * (1 + c.norm())) {
          out.push_back(Diagnostic{scene, gen.line, key,
                                   "the box reaches the wrong side of line wall '" + w.name + "'"});
          break;
        }
      }
    }
  }
  check_overlaps(spec, disks, out);
}

// ---- emitter --------------------------------------------------------------------------------

namespace {

std::string quote(const std::string& s) {
  std::string q = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        q += "\\\"";
        break;
      case '\\':
        q += "\\\\";
        break;
      case '\n':
        q += "\\n";
        break;
      case '\t':
        q += "\\t";
        break;
      case '\r':
        q += "\\r";
        break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          q += buf;
        } else {
          q += static_cast<char>(c);
        }
    }
  }
  return q + "\"";
}

std::string vec(const Vec2& v) {
  // Built with a stream: GCC 12 warns falsely (-Wrestrict, GCC bug 105329) on chained
  // std::string concatenation starting with a literal.
  std::ostringstream os;
  os << '[' << format_real(v.x()) << ", " << format_real(v.y()) << ']';
  return os.str();
}

const char* kind_name(scenes::AxisDriveSpec::Kind k) {
  switch (k) {
    case scenes::AxisDriveSpec::Kind::fixed:
      return "fixed";
    case scenes::AxisDriveSpec::Kind::velocity:
      return "velocity";
    case scenes::AxisDriveSpec::Kind::force:
      return "force";
    case scenes::AxisDriveSpec::Kind::pressure:
      return "pressure";
  }
  return "fixed";
}

const char* shape_name(scenes::WallSpec::Shape s) {
  switch (s) {
    case scenes::WallSpec::Shape::line:
      return "line";
    case scenes::WallSpec::Shape::segment:
      return "segment";
    case scenes::WallSpec::Shape::polyline:
      return "polyline";
  }
  return "segment";
}

std::string drive(const scenes::AxisDriveSpec& d) {
  return std::string("{ kind = \"") + kind_name(d.kind) + "\", value = " + format_real(d.value) +
         ", ramp_time = " + format_real(d.ramp_time) + " }";
}

std::string integer(std::int64_t v) {
  return std::to_string(v);
}
std::string integer(std::uint64_t v) {
  return std::to_string(static_cast<std::int64_t>(
      std::min<std::uint64_t>(v, std::numeric_limits<std::int64_t>::max())));
}

}  // namespace

std::string emit_scene_toml(const scenes::SceneSpec& s) {
  std::ostringstream os;
  os << "# resolved scene (overrides applied, defaults filled in)\n";
  os << "title = " << quote(s.title) << "\n";
  os << "gravity = " << vec(s.gravity) << "\n";
  for (const auto& m : s.materials) {
    os << "\n[[materials]]\nname = " << quote(m.name) << "\ndensity = " << format_real(m.density)
       << "\n";
  }
  for (const auto& l : s.pair_laws) {
    os << "\n[[laws]]\na = " << quote(l.material_a) << "\nb = " << quote(l.material_b);
    laws::for_each_parameter(l, [&](const auto& p, const Real& value) {
      os << "\n" << p.key << " = " << format_real(value);
    });
    os << "\n";
  }
  for (const auto& d : s.disks) {
    os << "\n[[disks]]\nx = " << format_real(d.position.x())
       << "\ny = " << format_real(d.position.y()) << "\nradius = " << format_real(d.radius)
       << "\nmaterial = " << quote(d.material) << "\nangle = " << format_real(d.angle)
       << "\nvx = " << format_real(d.velocity.x()) << "\nvy = " << format_real(d.velocity.y())
       << "\nomega = " << format_real(d.omega) << "\n";
  }
  for (const auto& g : s.disk_generators) {
    os << "\n[[generate]]\nbox = [" << format_real(g.x_min) << ", " << format_real(g.x_max) << ", "
       << format_real(g.y_min) << ", " << format_real(g.y_max) << "]"
       << "\ncount = " << integer(g.count) << "\nd_min = " << format_real(g.d_min)
       << "\nd_max = " << format_real(g.d_max) << "\ndistribution = " << quote(g.distribution)
       << "\nmaterial = " << quote(g.material) << "\nseed = " << integer(g.seed)
       << "\nmax_attempts = " << g.max_attempts << "\n";
  }
  for (const auto& f : s.disk_files) {
    os << "\n[[disk_file]]\npath = " << quote(f.path) << "\n";
    if (!f.material.empty()) os << "material = " << quote(f.material) << "\n";
    if (f.max_overlap > 0) os << "max_overlap = " << format_real(f.max_overlap) << "\n";
  }
  for (const auto& w : s.walls) {
    os << "\n[[walls]]\nname = " << quote(w.name) << "\nshape = " << quote(shape_name(w.shape))
       << "\npoints = [";
    for (std::size_t k = 0; k < w.points.size(); ++k) os << (k ? ", " : "") << vec(w.points[k]);
    os << "]\n";
    if (w.shape == scenes::WallSpec::Shape::line) os << "normal = " << vec(w.normal) << "\n";
    os << "material = " << quote(w.material) << "\n";
    if (w.mass > 0) os << "mass = " << format_real(w.mass) << "\n";
    os << "drive_x = " << drive(w.drive_x) << "\ndrive_y = " << drive(w.drive_y) << "\n";
  }
  for (const auto& l : s.loads) {
    os << "\n[[loads]]\nfirst = " << integer(l.first) << "\nlast = " << integer(l.last)
       << "\nforce = " << vec(l.force) << "\ntorque = " << format_real(l.torque) << "\n";
  }
  if (s.periodic.enabled) {
    os << "\n[periodic]\nx_min = " << format_real(s.periodic.x_min)
       << "\nx_max = " << format_real(s.periodic.x_max) << "\n";
  }
  const auto& v = s.solver;
  os << "\n[solver]\ndt = " << format_real(v.dt) << "\ntheta = " << format_real(v.theta)
     << "\nsteps = " << integer(v.steps) << "\nduration = " << format_real(v.duration)
     << "\ntolerance = " << format_real(v.tolerance) << "\ncriterion = " << quote(v.criterion)
     << "\nresidual_guard = " << format_real(v.residual_guard) << "\nmax_sweeps = " << v.max_sweeps
     << "\nmin_sweeps = " << v.min_sweeps << "\ncheck_every = " << v.check_every
     << "\norder = " << quote(v.order) << "\nseed = " << integer(v.seed)
     << "\nrelaxation = " << format_real(v.relaxation)
     << "\nalert_distance = " << format_real(v.alert_distance) << "\nkernel = " << quote(v.kernel)
     << "\n";
  // Written only when not the default, so that a resolved scene (and the checkpoint hash of
  // runs started before the key existed) stays the same for the default.
  if (v.method != scenes::SolverSpec{}.method) os << "method = " << quote(v.method) << "\n";
  if (v.lost_disks != "stop") os << "lost_disks = " << quote(v.lost_disks) << "\n";
  if (v.detection_skin != scenes::SolverSpec{}.detection_skin)
    os << "detection_skin = " << format_real(v.detection_skin) << "\n";
  if (v.reorder_every != scenes::SolverSpec{}.reorder_every)
    os << "reorder_every = " << integer(v.reorder_every) << "\n";
  os << "\n[bonds]\ncreate = " << (s.bonds.enabled ? "true" : "false")
     << "\nat_step = " << integer(s.bonds.at_step) << "\n";
  os << "\n[parallel]\nimbalance_threshold = " << format_real(s.parallel.imbalance_threshold)
     << "\ncheck_every = " << integer(s.parallel.check_every) << "\n";
  for (const auto& section : s.protocol_sections) os << "\n" << section->resolved_toml();
  const auto& o = s.output;
  os << "\n[output]\nfile = " << quote(o.file) << "\nframe_every = " << integer(o.frame_every)
     << "\ncontacts_every = " << integer(o.contacts_every)
     << "\ncontacts_average = " << format_real(o.contacts_average)
     << "\nobservables_every = " << integer(o.observables_every)
     << "\nprogress_seconds = " << format_real(o.progress_seconds) << "\n";
  return os.str();
}

}  // namespace talus::io::detail

namespace talus::io {

std::string toml_real(Real v) {
  return detail::format_real(v);
}
std::string toml_string(const std::string& s) {
  return detail::quote(s);
}
std::string toml_integer(std::int64_t v) {
  return detail::integer(v);
}
std::string toml_bool(bool v) {
  return v ? "true" : "false";
}

}  // namespace talus::io
