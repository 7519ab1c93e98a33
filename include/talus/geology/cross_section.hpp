// A geological cross-section for the landslide scenes (thesis chapter 5): the model's box,
// its material domains (layers) and its named boundary lines (rupture surface SR, frontal
// buttress BF, separation surface SS, other walls, the free surface, layer interfaces), read
// from a GeoJSON FeatureCollection (RFC 7946) that GIS and drawing tools write, in metres of
// the section's own plane (x along the section, y up). docs/input.md, "Cross-section files",
// is the format's reference. JSON is parsed by nlohmann/json, geometry is checked with
// Boost.Geometry.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "talus/core/types.hpp"

namespace talus::geology {

/// What a feature of the section is. Polygons: `box`, `layer`; lines: the rest.
enum class Role {
  box,                 ///< the region of the model: no disk outside it (one, required)
  layer,               ///< a material domain (at least one): disks deposited in it get its material
  rupture_surface,     ///< SR: a wall line (the landslide's base)
  frontal_buttress,    ///< BF: a wall line
  separation_surface,  ///< SS: a wall line
  boundary,            ///< any other wall line of the box
  free_surface,        ///< the ground surface (not a wall)
  interface,           ///< a boundary between layers (not a wall)
};

/// The role's name in the file ("rupture_surface", ...).
std::string_view role_name(Role role);
/// The role named `name`, if any.
std::optional<Role> role_from_name(std::string_view name);
/// Whether features of this role are polygons (box, layer) or lines (the others).
bool is_polygon_role(Role role);
/// Whether lines of this role are walls of the model (SR, BF, SS, boundary).
bool is_wall_role(Role role);

/// One feature of the section.
struct Feature {
  std::string name;
  Role role = Role::boundary;
  int index = 0;  ///< position in the file's `features` array (0-based)
  /// A line: its vertices in order. A polygon: its ring, counter-clockwise, without the
  /// repeated closing point.
  std::vector<Vec2> points;
};

/// A validated cross-section.
class CrossSection {
 public:
  CrossSection(std::string path, std::string title, std::vector<Feature> features);

  const std::string& path() const { return path_; }
  /// The collection's "name" member ("" when absent).
  const std::string& title() const { return title_; }
  const std::vector<Feature>& features() const { return features_; }
  /// The feature named `name`, or nullptr.
  const Feature* find(std::string_view name) const;
  const Feature& box() const;
  /// The layers in file order.
  std::vector<const Feature*> layers() const;
  /// The wall lines (SR, BF, SS, boundary) in file order.
  std::vector<const Feature*> walls() const;
  /// The index into layers() of the layer containing `p` (on its boundary counts), or -1.
  int layer_at(const Vec2& p) const;
  /// The outline of the union of the layers (the domain the slope's disks fill): one ring,
  /// counter-clockwise, without the repeated closing point and without collinear corners (a
  /// layer interface ending on a wall line leaves none; collinear: within 1e-8 of the
  /// section's size). Throws InputError naming the file when
  /// the layers do not form one region without holes.
  std::vector<Vec2> layers_outline() const;

 private:
  std::string path_, title_;
  std::vector<Feature> features_;
};

/// Reads and validates a cross-section file. Every problem found is reported at once as an
/// InputError whose diagnostics name the file, the feature ("features[3] 'SR'") and what is
/// wrong: unreadable file, JSON syntax (with line and column), not a FeatureCollection,
/// units other than metres or a geographic CRS, a feature without a name or role, a name used
/// twice, an unknown role, a geometry that does not match the role, malformed or
/// out-of-range coordinates (|x|, |y| ≤ 1e7 m), a line with fewer than two distinct points or
/// crossing itself, a polygon that is open, has holes, has fewer than three corners or
/// crosses itself, no box or more than one, no layer, a layer not inside the box, two layers
/// overlapping, a wall line leaving the box.
CrossSection read_cross_section(const std::string& path);

/// The same from the file's text; `path` is used in the messages only.
CrossSection parse_cross_section(const std::string& text, const std::string& path);

/// Geometry of a polygon ring (counter-clockwise, not repeated closing point).
Real polygon_area(const std::vector<Vec2>& ring);
/// Whether `p` is inside the ring or on its boundary.
bool polygon_covers(const std::vector<Vec2>& ring, const Vec2& p);
/// Distance from `p` to the ring's boundary (0 on it).
Real distance_to_ring(const std::vector<Vec2>& ring, const Vec2& p);

}  // namespace talus::geology
