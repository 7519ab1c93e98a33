#include "talus/prep/slope_file.hpp"

#include "prepared_file.hpp"

#include <hdf5.h>

#include <sstream>
#include <utility>

#include "talus/core/error.hpp"
#include "talus/h5/hdf5_file.hpp"

namespace talus::prep {

namespace {

using h5::Id;
using h5::Reader;
using h5::Writer;

constexpr const char* kFormat = "talus prepared slope";
constexpr std::int64_t kFormatVersion = 1;

/// Names in one string attribute, one per line (names hold no newline: they come from the
/// scene and the cross-section, whose readers refuse none of it, so this checks).
std::string join_lines(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t k = 0; k < names.size(); ++k) {
    TALUS_REQUIRE(names[k].find('\n') == std::string::npos,
                  "write_slope: a name with a newline: '" << names[k] << "'");
    out += (k ? "\n" : "") + names[k];
  }
  return out;
}

std::vector<std::string> split_lines(const std::string& text, std::size_t count) {
  std::vector<std::string> out;
  if (count == 0) return out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  if (text.empty() || text.back() == '\n') out.emplace_back();
  return out;
}

/// The root attributes before the layers and walls, and after them, in the order they are
/// written (h5::AttrsOut / AttrsIn).
template <class A, class S>
void source(const A& a, S& s) {
  a.str("talus_version", s.talus_version);
  a.str("preparation", s.preparation);
  a.str("cross_section", s.cross_section);
  a.str("cross_section_text", s.cross_section_text);
}
template <class A, class S>
void measures(const A& a, S& s) {
  a.f64("gravity_x", s.gravity.x());
  a.f64("gravity_y", s.gravity.y());
  a.f64("packing_fraction", s.packing_fraction);
  a.f64("coordination", s.coordination);
  a.f64("coordination_nonrattler", s.coordination_nonrattler);
  a.i64("interlayer_bonds", s.interlayer_bonds);
  a.i64("interlayer_contacts", s.interlayer_contacts);
  a.i64("wall_bonds", s.wall_bonds);
  a.i64("settling_steps", s.settling_steps);
  a.f64("settling_time", s.settling_time);
  a.f64("deposition_seconds", s.deposition_seconds);
}

}  // namespace

void write_slope(const std::string& path, const PreparedSlope& s) {
  const std::size_t n = s.radius.size(), layers = s.layer_names.size();
  TALUS_REQUIRE(s.position.size() == n && s.layer.size() == n,
                "write_slope: positions, radii and layers differ");
  TALUS_REQUIRE(s.layer_materials.size() == layers && s.layer_density.size() == layers &&
                    s.layer_disks.size() == layers && s.layer_bonds.size() == layers,
                "write_slope: per-layer lists differ");
  h5::write_file_atomically(path, [&](const Writer& w) {
    const hid_t root = w.file;
    w.format(kFormat, kFormatVersion);
    source(h5::AttrsOut{w}, s);
    w.attr_i64(root, "n_disks", static_cast<std::int64_t>(n));
    w.attr_i64(root, "n_layers", static_cast<std::int64_t>(layers));
    w.attr_str(root, "layer_names", join_lines(s.layer_names));
    w.attr_str(root, "layer_materials", join_lines(s.layer_materials));
    std::vector<std::string> names, roles, materials;
    for (const SlopeWall& wall : s.walls) {
      names.push_back(wall.name);
      roles.push_back(wall.role);
      materials.push_back(wall.material);
    }
    w.attr_i64(root, "n_walls", static_cast<std::int64_t>(s.walls.size()));
    w.attr_str(root, "wall_names", join_lines(names));
    w.attr_str(root, "wall_roles", join_lines(roles));
    w.attr_str(root, "wall_materials", join_lines(materials));
    measures(h5::AttrsOut{w}, s);
    detail::write_disks(w, s.position, s.radius);
    w.i64("layer", s.layer, 1);
    w.f64("layer_density", s.layer_density, 1, "kg m-2");
    w.i64("layer_disks", s.layer_disks, 1);
    w.i64("layer_bonds", s.layer_bonds, 1);
    // The walls' polylines, one after the other: wall k has the points
    // wall_points[wall_offset[k] .. wall_offset[k + 1]).
    std::vector<double> pts;
    std::vector<std::int64_t> offset{0};
    for (const SlopeWall& wall : s.walls) {
      for (const Vec2& p : wall.points) {
        pts.push_back(p.x());
        pts.push_back(p.y());
      }
      offset.push_back(static_cast<std::int64_t>(pts.size() / 2));
    }
    w.f64("wall_points", pts, 2, "m");
    w.i64("wall_offset", offset, 1);
  });
}

PreparedSlope read_slope(const std::string& path) {
  const Id file = detail::open_prepared(path, "prepared slope", "slope", kFormat, kFormatVersion);
  Reader r{file.get(), path, kFormat};
  PreparedSlope s;
  source(h5::AttrsIn{r}, s);
  const std::int64_t n_layers = r.attr_i64("n_layers"), n_walls = r.attr_i64("n_walls");
  if (n_layers < 1) r.bad("n_layers < 1");
  if (n_walls < 0) r.bad("n_walls < 0");
  const auto layers = static_cast<std::size_t>(n_layers), walls = static_cast<std::size_t>(n_walls);
  s.layer_names = split_lines(r.attr_str("layer_names"), layers);
  s.layer_materials = split_lines(r.attr_str("layer_materials"), layers);
  if (s.layer_names.size() != layers || s.layer_materials.size() != layers)
    r.bad("layer_names or layer_materials do not list n_layers names");
  const auto names = split_lines(r.attr_str("wall_names"), walls);
  const auto roles = split_lines(r.attr_str("wall_roles"), walls);
  const auto materials = split_lines(r.attr_str("wall_materials"), walls);
  if (names.size() != walls || roles.size() != walls || materials.size() != walls)
    r.bad("wall_names, wall_roles or wall_materials do not list n_walls names");
  measures(h5::AttrsIn{r}, s);
  detail::read_disks(r, s.position, s.radius);
  s.layer = r.i64("layer", 1);
  const std::size_t n = s.radius.size();
  if (s.layer.size() != n) r.bad("layer and radius have different lengths");
  for (std::size_t k = 0; k < n; ++k) {
    if (s.layer[k] < 0 || s.layer[k] >= n_layers)
      r.bad("disk " + std::to_string(k) + " has layer " + std::to_string(s.layer[k]) +
            " (the file has " + std::to_string(n_layers) + ")");
  }
  s.layer_density = r.f64("layer_density", 1);
  s.layer_disks = r.i64("layer_disks", 1);
  s.layer_bonds = r.i64("layer_bonds", 1);
  if (s.layer_density.size() != layers || s.layer_disks.size() != layers ||
      s.layer_bonds.size() != layers)
    r.bad("layer_density, layer_disks or layer_bonds do not have n_layers rows");
  for (Real rho : s.layer_density)
    if (!(rho > 0)) r.bad("a layer density is not > 0");
  const auto pts = r.f64("wall_points", 2);
  const auto offset = r.i64("wall_offset", 1);
  if (offset.size() != walls + 1 || offset.front() != 0 ||
      offset.back() != static_cast<std::int64_t>(pts.size() / 2))
    r.bad("wall_offset does not match wall_points and n_walls");
  for (std::size_t k = 0; k < walls; ++k) {
    SlopeWall w{names[k], roles[k], materials[k], {}};
    if (offset[k + 1] - offset[k] < 2) r.bad("wall '" + w.name + "' has fewer than 2 points");
    for (std::int64_t p = offset[k]; p < offset[k + 1]; ++p) {
      const Vec2 v(pts[2 * static_cast<std::size_t>(p)], pts[2 * static_cast<std::size_t>(p) + 1]);
      if (!v.allFinite()) r.bad("wall '" + w.name + "' has a non-finite point");
      w.points.push_back(v);
    }
    s.walls.push_back(std::move(w));
  }
  return s;
}

}  // namespace talus::prep
