#include "talus/geology/cross_section.hpp"

#include <boost/geometry.hpp>
#include <boost/geometry/geometries/linestring.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include "talus/core/error.hpp"

namespace talus::geology {

namespace {

namespace bg = boost::geometry;
using Point = bg::model::d2::point_xy<double>;
using Ring = bg::model::ring<Point>;  // clockwise, closed (Boost's default)
using Polygon = bg::model::polygon<Point>;
using Line = bg::model::linestring<Point>;
using MultiPolygon = bg::model::multi_polygon<Polygon>;
using json = nlohmann::json;

constexpr double kMaxCoordinate = 1e7;  // metres: larger values are a unit or CRS mistake
constexpr int kLineSamples = 32;        // points tested per segment of a wall line

struct RoleEntry {
  Role role;
  std::string_view name;
};
constexpr std::array<RoleEntry, 8> kRoles{{{Role::box, "box"},
                                           {Role::layer, "layer"},
                                           {Role::rupture_surface, "rupture_surface"},
                                           {Role::frontal_buttress, "frontal_buttress"},
                                           {Role::separation_surface, "separation_surface"},
                                           {Role::boundary, "boundary"},
                                           {Role::free_surface, "free_surface"},
                                           {Role::interface, "interface"}}};

std::string role_list() {
  std::string s;
  for (const RoleEntry& r : kRoles) {
    if (!s.empty()) s += ", ";
    s += r.name;
  }
  return s;
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

std::string point_text(const Vec2& p) {
  return "(" + fmt(p.x()) + ", " + fmt(p.y()) + ")";
}

/// Collects the problems of one file.
struct Problems {
  std::string path;
  std::vector<Diagnostic> list;
  void add(const std::string& where, const std::string& what, int line = 0) {
    list.push_back(Diagnostic{path, line, where, what});
  }
};

std::string feature_key(int index, const std::string& name) {
  std::string k = "features[" + std::to_string(index) + "]";
  if (!name.empty()) k += " '" + name + "'";
  return k;
}

/// Parses a GeoJSON position list; false (with a problem added) when malformed.
bool read_positions(const json& coords, std::vector<Vec2>& out, const std::string& key,
                    const std::string& what, Problems& p) {
  if (!coords.is_array()) {
    p.add(key, what + " must be an array of [x, y] positions");
    return false;
  }
  out.clear();
  for (std::size_t k = 0; k < coords.size(); ++k) {
    const json& c = coords[k];
    const std::string at = what + " position " + std::to_string(k);
    if (!c.is_array() || c.size() < 2 || c.size() > 3 || !c[0].is_number() || !c[1].is_number() ||
        (c.size() == 3 && !c[2].is_number())) {
      p.add(key, at + " is not [x, y] (numbers; an optional third, altitude, is ignored)");
      return false;
    }
    const double x = c[0].get<double>(), y = c[1].get<double>();
    if (!std::isfinite(x) || !std::isfinite(y) || std::abs(x) > kMaxCoordinate ||
        std::abs(y) > kMaxCoordinate) {
      p.add(key, at + " " + point_text(Vec2(x, y)) + " is out of range (|x|, |y| <= 1e7 m: " +
                     "coordinates are metres in the section's plane)");
      return false;
    }
    out.emplace_back(x, y);
  }
  return true;
}

Line to_line(const std::vector<Vec2>& pts) {
  Line l;
  for (const Vec2& v : pts) bg::append(l, Point(v.x(), v.y()));
  return l;
}

/// A Boost polygon (clockwise, closed) of a counter-clockwise open ring.
Polygon to_polygon(const std::vector<Vec2>& ring) {
  Polygon poly;
  for (const Vec2& v : ring) bg::append(poly.outer(), Point(v.x(), v.y()));
  bg::correct(poly);
  return poly;
}

/// The first crossing of two non-adjacent segments of a closed (or open) vertex list.
std::optional<Vec2> first_crossing(const std::vector<Vec2>& pts, bool closed) {
  const std::size_t n = pts.size(), segs = closed ? n : n - 1;
  for (std::size_t a = 0; a < segs; ++a)
    for (std::size_t b = a + 1; b < segs; ++b) {
      const bool adjacent = b == a + 1 || (closed && a == 0 && b == segs - 1);
      const Vec2 p = pts[a], r = pts[(a + 1) % n] - p, q = pts[b], s = pts[(b + 1) % n] - q;
      const double den = r.x() * s.y() - r.y() * s.x();
      const Vec2 qp = q - p;
      if (den == 0) {
        // Parallel: overlapping collinear segments cross (share more than a vertex).
        if (qp.x() * r.y() - qp.y() * r.x() != 0) continue;
        const double rr = r.squaredNorm();
        if (rr == 0) continue;
        const double t0 = qp.dot(r) / rr, t1 = (qp + s).dot(r) / rr;
        const double lo = std::max(0.0, std::min(t0, t1)), hi = std::min(1.0, std::max(t0, t1));
        if (hi > lo) return p + lo * r;
        if (!adjacent && hi == lo) return p + lo * r;
        continue;
      }
      const double t = (qp.x() * s.y() - qp.y() * s.x()) / den;
      const double u = (qp.x() * r.y() - qp.y() * r.x()) / den;
      if (t < 0 || t > 1 || u < 0 || u > 1) continue;
      if (adjacent) continue;  // adjacent segments meet at their shared vertex
      return p + t * r;
    }
  return std::nullopt;
}

/// The points without consecutive repeats (a drawing tool's double click is not an error).
std::vector<Vec2> without_repeats(const std::vector<Vec2>& points) {
  std::vector<Vec2> pts;
  for (const Vec2& v : points)
    if (pts.empty() || v != pts.back()) pts.push_back(v);
  return pts;
}

void check_line(Feature& f, const std::string& key, Problems& p) {
  std::vector<Vec2> pts = without_repeats(f.points);
  if (pts.size() < 2) {
    p.add(key, "a line needs at least two distinct points");
    return;
  }
  if (auto x = first_crossing(pts, false)) {
    p.add(key, "the line crosses itself at " + point_text(*x));
    return;
  }
  f.points = std::move(pts);
}

void check_polygon(Feature& f, const json& rings, const std::string& key, Problems& p) {
  if (!rings.is_array() || rings.empty()) {
    p.add(key, "a Polygon's coordinates must be an array of rings");
    return;
  }
  if (rings.size() > 1) {
    p.add(key, "the polygon has " + std::to_string(rings.size() - 1) +
                   " hole(s): holes are not supported (split it into polygons without holes)");
    return;
  }
  std::vector<Vec2> ring;
  if (!read_positions(rings[0], ring, key, "ring", p)) return;
  if (ring.size() < 2 || ring.front() != ring.back()) {
    p.add(key, "the polygon is open: its ring must end at its first point " +
                   (ring.empty() ? std::string() : point_text(ring.front())) +
                   " (GeoJSON rings are closed)");
    return;
  }
  ring.pop_back();
  std::vector<Vec2> pts = without_repeats(ring);
  while (pts.size() > 1 && pts.back() == pts.front()) pts.pop_back();
  if (pts.size() < 3) {
    p.add(key, "the polygon has fewer than three distinct corners");
    return;
  }
  if (auto x = first_crossing(pts, true)) {
    p.add(key, "the polygon's boundary crosses itself at " + point_text(*x));
    return;
  }
  const double twice_area = 2 * polygon_area(pts);
  if (twice_area == 0) {
    p.add(key, "the polygon has zero area");
    return;
  }
  if (twice_area < 0) std::reverse(pts.begin(), pts.end());  // store counter-clockwise
  std::string reason;
  if (!bg::is_valid(to_polygon(pts), reason)) {
    p.add(key, "the polygon is not valid: " + reason);
    return;
  }
  f.points = std::move(pts);
}

/// Line and column (1-based) of a byte offset of `text`.
std::pair<int, int> line_column(const std::string& text, std::size_t byte) {
  int line = 1, col = 1;
  for (std::size_t k = 0; k < byte && k < text.size(); ++k) {
    if (text[k] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {line, col};
}

void check_collection_members(const json& doc, Problems& p) {
  if (doc.contains("units")) {
    const json& u = doc["units"];
    if (!u.is_string() || (u.get<std::string>() != "m" && u.get<std::string>() != "metre" &&
                           u.get<std::string>() != "meter"))
      p.add("units", "must be \"m\": the section's coordinates are metres (got " + u.dump() + ")");
  }
  if (doc.contains("crs")) {
    const std::string crs = doc["crs"].dump();
    for (const char* geographic : {"CRS84", "4326", "4258", "4269", "4979"})
      if (crs.find(geographic) != std::string::npos) {
        p.add("crs",
              "is a geographic (longitude, latitude) system " + crs +
                  ": a cross-section is drawn in metres in its own plane (x along the section, "
                  "y up)");
        break;
      }
  }
}

/// Checks between features: one box, a layer at least, layers inside the box and apart, walls
/// inside the box.
void check_together(const std::vector<Feature>& features, Problems& p) {
  const Feature* box = nullptr;
  int n_boxes = 0, n_layers = 0;
  for (const Feature& f : features) {
    if (f.role == Role::box) {
      ++n_boxes;
      if (!box) box = &f;
    }
    if (f.role == Role::layer) ++n_layers;
  }
  if (n_boxes == 0)
    p.add("features", "no feature has role \"box\" (the model's region, a Polygon)");
  if (n_boxes > 1) {
    std::string names;
    for (const Feature& f : features)
      if (f.role == Role::box) names += (names.empty() ? "'" : ", '") + f.name + "'";
    p.add("features", "more than one box: " + names);
  }
  if (n_layers == 0)
    p.add("features", "no feature has role \"layer\" (a material domain, a Polygon)");
  if (!box || box->points.empty()) return;
  const Polygon box_poly = to_polygon(box->points);
  const double box_area = bg::area(box_poly);
  Vec2 lo = box->points[0], hi = lo;
  for (const Vec2& v : box->points) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }

  std::vector<std::pair<const Feature*, Polygon>> layers;
  for (const Feature& f : features) {
    if (f.role != Role::layer || f.points.empty()) continue;
    Polygon poly = to_polygon(f.points);
    const double area = bg::area(poly);
    MultiPolygon outside;
    bg::difference(poly, box_poly, outside);
    const double out_area = bg::area(outside);
    if (out_area > 1e-9 * std::max(area, box_area))
      p.add(feature_key(f.index, f.name),
            "the layer is not inside the box '" + box->name + "': " + fmt(out_area) + " m² (" +
                fmt(100 * out_area / area) + " % of it) lies outside");
    layers.emplace_back(&f, std::move(poly));
  }
  for (std::size_t a = 0; a < layers.size(); ++a)
    for (std::size_t b = a + 1; b < layers.size(); ++b) {
      MultiPolygon both;
      bg::intersection(layers[a].second, layers[b].second, both);
      const double shared = bg::area(both);
      const double smaller = std::min(bg::area(layers[a].second), bg::area(layers[b].second));
      if (shared > 1e-9 * smaller)
        p.add(feature_key(layers[b].first->index, layers[b].first->name),
              "the layer overlaps layer '" + layers[a].first->name + "' by " + fmt(shared) +
                  " m²: layers must not overlap (they may share edges)");
    }
  // A wall line usually runs along the box's boundary: it may not leave the box by more than
  // a millionth of the box's size, tested along every segment (a non-convex box can be left
  // and re-entered between two vertices).
  const double tol_outside = 1e-6 * (hi - lo).norm();
  for (const Feature& f : features) {
    if (!is_wall_role(f.role) || f.points.size() < 2) continue;
    double worst = 0;
    Vec2 worst_at = f.points[0];
    for (std::size_t k = 0; k + 1 < f.points.size(); ++k)
      for (int s = 0; s <= kLineSamples; ++s) {
        const Vec2 q = f.points[k] + (f.points[k + 1] - f.points[k]) * (double(s) / kLineSamples);
        const double d = bg::distance(Point(q.x(), q.y()), box_poly);
        if (d > worst) {
          worst = d;
          worst_at = q;
        }
      }
    if (worst > tol_outside)
      p.add(feature_key(f.index, f.name), "the wall line leaves the box '" + box->name +
                                              "': it passes " + fmt(worst) + " m outside at " +
                                              point_text(worst_at));
  }
}

}  // namespace

std::string_view role_name(Role role) {
  for (const RoleEntry& r : kRoles)
    if (r.role == role) return r.name;
  return "unknown";
}

std::optional<Role> role_from_name(std::string_view name) {
  for (const RoleEntry& r : kRoles)
    if (r.name == name) return r.role;
  return std::nullopt;
}

bool is_polygon_role(Role role) {
  return role == Role::box || role == Role::layer;
}

bool is_wall_role(Role role) {
  return role == Role::rupture_surface || role == Role::frontal_buttress ||
         role == Role::separation_surface || role == Role::boundary;
}

CrossSection::CrossSection(std::string path, std::string title, std::vector<Feature> features)
    : path_(std::move(path)), title_(std::move(title)), features_(std::move(features)) {}

const Feature* CrossSection::find(std::string_view name) const {
  for (const Feature& f : features_)
    if (f.name == name) return &f;
  return nullptr;
}

const Feature& CrossSection::box() const {
  for (const Feature& f : features_)
    if (f.role == Role::box) return f;
  throw RuntimeError("cross-section " + path_ + " has no box");
}

std::vector<const Feature*> CrossSection::layers() const {
  std::vector<const Feature*> out;
  for (const Feature& f : features_)
    if (f.role == Role::layer) out.push_back(&f);
  return out;
}

std::vector<const Feature*> CrossSection::walls() const {
  std::vector<const Feature*> out;
  for (const Feature& f : features_)
    if (is_wall_role(f.role)) out.push_back(&f);
  return out;
}

int CrossSection::layer_at(const Vec2& p) const {
  int k = 0;
  for (const Feature* f : layers()) {
    if (polygon_covers(f->points, p)) return k;
    ++k;
  }
  return -1;
}

std::vector<Vec2> CrossSection::layers_outline() const {
  MultiPolygon all;
  for (const Feature* f : layers()) {
    MultiPolygon next;
    bg::union_(all, to_polygon(f->points), next);
    all = std::move(next);
  }
  if (all.size() != 1 || !all.front().inners().empty())
    throw InputError(
        {Diagnostic{path_, 0, "layers",
                    "the layers form " + std::to_string(all.size()) + " region(s)" +
                        (all.size() == 1 ? " with holes" : "") +
                        ": the slope is deposited into their union, which must be one "
                        "region without holes (adjacent layers share their interface)"}});
  // Boost's ring: clockwise and closed; ours: counter-clockwise, open, no collinear corners.
  std::vector<Vec2> ring;
  const auto& outer = all.front().outer();
  for (auto it = outer.rbegin(); it + 1 != outer.rend(); ++it) ring.emplace_back(it->x(), it->y());
  Real size = 0;
  for (const Vec2& v : ring) size = std::max(size, v.cwiseAbs().maxCoeff());
  for (bool removed = true; removed && ring.size() > 3;) {
    removed = false;
    for (std::size_t k = 0; k < ring.size() && ring.size() > 3; ++k) {
      const Vec2& a = ring[(k + ring.size() - 1) % ring.size()];
      const Vec2& b = ring[k];
      const Vec2& c = ring[(k + 1) % ring.size()];
      // b within 1e-8 of the section's size of the line a-c (coordinates written with six
      // decimals put an interface's end on a wall line only to a micrometre).
      const Vec2 u = b - a, w = c - b, ac = c - a;
      if (std::abs(u.x() * ac.y() - u.y() * ac.x()) <= 1e-8 * size * ac.norm() && u.dot(w) > 0) {
        ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(k));
        removed = true;
      }
    }
  }
  return ring;
}

CrossSection parse_cross_section(const std::string& text, const std::string& path) {
  Problems p{path, {}};
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    const auto [line, col] = line_column(text, e.byte > 0 ? e.byte - 1 : 0);
    std::string what = e.what();
    const auto pos = what.find("syntax error");
    if (pos != std::string::npos) what = what.substr(pos);
    p.add("", "column " + std::to_string(col) + ": not valid JSON: " + what, line);
    throw InputError(p.list);
  } catch (const json::exception& e) {
    // out_of_range 406, "number overflow parsing '1e400'": a number beyond a double's range
    // (found by fuzzing); it names the number, not its place: the line is that of its first
    // occurrence.
    std::string what = e.what();
    if (const auto pos = what.find("] "); pos != std::string::npos) what = what.substr(pos + 2);
    int line = 0;
    const auto open = what.find('\''), close = what.rfind('\'');
    if (open != std::string::npos && close > open + 1) {
      const auto at = text.find(what.substr(open + 1, close - open - 1));
      if (at != std::string::npos) line = line_column(text, at).first;
    }
    p.add("", "not valid JSON: " + what, line);
    throw InputError(p.list);
  }
  if (!doc.is_object() || !doc.contains("type") || doc["type"] != "FeatureCollection") {
    p.add("type",
          "the file must be a GeoJSON FeatureCollection ({\"type\": "
          "\"FeatureCollection\", \"features\": [...]})");
    throw InputError(p.list);
  }
  if (!doc.contains("features") || !doc["features"].is_array()) {
    p.add("features", "missing or not an array");
    throw InputError(p.list);
  }
  check_collection_members(doc, p);
  std::string title;
  if (doc.contains("name") && doc["name"].is_string()) title = doc["name"].get<std::string>();

  std::vector<Feature> features;
  std::map<std::string, int> first_index;  // name -> index of the feature that has it
  const json& list = doc["features"];
  for (std::size_t i = 0; i < list.size(); ++i) {
    const json& jf = list[i];
    const int index = static_cast<int>(i);
    std::string name;
    if (jf.is_object() && jf.contains("properties") && jf["properties"].is_object() &&
        jf["properties"].contains("name") && jf["properties"]["name"].is_string())
      name = jf["properties"]["name"].get<std::string>();
    const std::string key = feature_key(index, name);
    if (!jf.is_object() || !jf.contains("type") || jf["type"] != "Feature") {
      p.add(key,
            "not a GeoJSON Feature ({\"type\": \"Feature\", \"geometry\": ..., "
            "\"properties\": ...})");
      continue;
    }
    if (!jf.contains("properties") || !jf["properties"].is_object()) {
      p.add(key, "has no \"properties\" object (it needs \"name\" and \"role\")");
      continue;
    }
    const json& props = jf["properties"];
    bool ok = true;
    if (name.empty()) {
      p.add(key, "has no \"name\" (a non-empty string property)");
      ok = false;
    } else if (auto it = first_index.find(name); it != first_index.end()) {
      p.add(key, "the name '" + name + "' is used twice (first by features[" +
                     std::to_string(it->second) + "]): names must be unique");
      ok = false;
    } else {
      first_index.emplace(name, index);
    }
    std::optional<Role> role;
    if (!props.contains("role") || !props["role"].is_string()) {
      p.add(key, "has no \"role\" (one of: " + role_list() + ")");
      ok = false;
    } else if (!(role = role_from_name(props["role"].get<std::string>()))) {
      p.add(key, "unknown role '" + props["role"].get<std::string>() + "' (one of: " + role_list() +
                     ")");
      ok = false;
    }
    if (!jf.contains("geometry") || !jf["geometry"].is_object() ||
        !jf["geometry"].contains("type") || !jf["geometry"]["type"].is_string() ||
        !jf["geometry"].contains("coordinates")) {
      p.add(key, "has no geometry (a LineString or a Polygon with coordinates)");
      continue;
    }
    if (!ok) continue;
    const std::string type = jf["geometry"]["type"].get<std::string>();
    const json& coords = jf["geometry"]["coordinates"];
    Feature f;
    f.name = name;
    f.role = *role;
    f.index = index;
    if (is_polygon_role(*role)) {
      if (type != "Polygon") {
        p.add(key, "role '" + std::string(role_name(*role)) + "' needs a Polygon, not a " + type);
        continue;
      }
      check_polygon(f, coords, key, p);
    } else {
      if (type != "LineString") {
        p.add(key,
              "role '" + std::string(role_name(*role)) + "' needs a LineString, not a " + type);
        continue;
      }
      if (!read_positions(coords, f.points, key, "line", p)) continue;
      check_line(f, key, p);
    }
    if (!f.points.empty()) features.push_back(std::move(f));
  }
  if (p.list.empty()) {
    try {
      check_together(features, p);
    } catch (const boost::geometry::exception& e) {
      p.add("features", std::string("the features could not be compared: ") + e.what());
    }
  }
  if (!p.list.empty()) throw InputError(p.list);
  return CrossSection(path, title, std::move(features));
}

CrossSection read_cross_section(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError({Diagnostic{path, 0, "", "cannot open the cross-section file"}});
  std::ostringstream os;
  os << in.rdbuf();
  return parse_cross_section(os.str(), path);
}

Real polygon_area(const std::vector<Vec2>& ring) {
  Real twice = 0;
  for (std::size_t k = 0; k < ring.size(); ++k) {
    const Vec2& a = ring[k];
    const Vec2& b = ring[(k + 1) % ring.size()];
    twice += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * twice;
}

bool polygon_covers(const std::vector<Vec2>& ring, const Vec2& p) {
  return bg::covered_by(Point(p.x(), p.y()), to_polygon(ring));
}

Real distance_to_ring(const std::vector<Vec2>& ring, const Vec2& p) {
  Line boundary = to_line(ring);
  if (!ring.empty()) bg::append(boundary, Point(ring.front().x(), ring.front().y()));
  return bg::distance(Point(p.x(), p.y()), boundary);
}

}  // namespace talus::geology
