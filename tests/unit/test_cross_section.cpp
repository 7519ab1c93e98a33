// The cross-section files of the landslide scenes (geology/cross_section.hpp): a valid
// section is read with its roles, orientation and geometry queries; every class of error is
// reported with the file, the feature and what is wrong, all at once.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "talus/core/error.hpp"
#include "talus/geology/cross_section.hpp"
#include "talus/prep/deposition.hpp"

namespace {

using namespace talus;
using geology::Role;

std::string line(const std::string& name, const std::string& role, const std::string& coords) {
  return R"({"type": "Feature", "properties": {"name": ")" + name + R"(", "role": ")" + role +
         R"("}, "geometry": {"type": "LineString", "coordinates": )" + coords + "}}";
}
std::string polygon(const std::string& name, const std::string& role, const std::string& ring) {
  return R"({"type": "Feature", "properties": {"name": ")" + name + R"(", "role": ")" + role +
         R"("}, "geometry": {"type": "Polygon", "coordinates": [)" + ring + "]}}";
}
std::string collection(const std::string& features, const std::string& extra = "") {
  return R"({"type": "FeatureCollection", "name": "test slope", )" + extra + R"("features": [)" +
         features + "]}";
}

// A 100 m x 40 m box on a floor inclined from (0, 0) to (100, 20), two layers above the
// floor, the floor as SR (two segments) and the right side as BF.
const std::string kBox = "[[0,0],[100,20],[100,40],[0,40],[0,0]]";
const std::string kLower = "[[0,0],[100,20],[100,30],[0,10],[0,0]]";
const std::string kUpper = "[[0,10],[100,30],[100,40],[0,20],[0,10]]";
std::string valid_features() {
  return polygon("box", "box", kBox) + "," + polygon("lower", "layer", kLower) + "," +
         polygon("upper", "layer", kUpper) + "," +
         line("SR", "rupture_surface", "[[0,0],[50,10],[100,20]]") + "," +
         line("BF", "frontal_buttress", "[[100,20],[100,40]]") + "," +
         line("top", "free_surface", "[[0,20],[100,40]]");
}

/// The diagnostics of parsing `text`, one string each ("key: message"); empty when it parses.
std::vector<std::string> problems(const std::string& text) {
  try {
    geology::parse_cross_section(text, "slope.geojson");
  } catch (const InputError& e) {
    std::vector<std::string> out;
    for (const Diagnostic& d : e.diagnostics()) {
      EXPECT_EQ(d.file, "slope.geojson");
      out.push_back(d.key + ": " + d.message);
    }
    return out;
  }
  return {};
}

bool contains(const std::vector<std::string>& list, const std::string& part) {
  for (const std::string& s : list)
    if (s.find(part) != std::string::npos) return true;
  return false;
}

std::string joined(const std::vector<std::string>& list) {
  std::string s;
  for (const std::string& x : list) s += x + "\n";
  return s;
}

}  // namespace

TEST(CrossSection, ReadsRolesGeometryAndLayers) {
  const geology::CrossSection cs =
      geology::parse_cross_section(collection(valid_features()), "slope.geojson");
  EXPECT_EQ(cs.title(), "test slope");
  ASSERT_EQ(cs.features().size(), 6u);
  EXPECT_EQ(cs.box().name, "box");
  ASSERT_EQ(cs.layers().size(), 2u);
  EXPECT_EQ(cs.layers()[1]->name, "upper");
  ASSERT_EQ(cs.walls().size(), 2u);  // SR and BF; the free surface is not a wall
  EXPECT_EQ(cs.walls()[0]->role, Role::rupture_surface);
  EXPECT_EQ(cs.find("BF")->index, 4);
  EXPECT_EQ(cs.find("nothing"), nullptr);
  // Rings are stored counter-clockwise without the closing point, whatever the file's order.
  const auto& ring = cs.find("lower")->points;
  ASSERT_EQ(ring.size(), 4u);
  EXPECT_NEAR(geology::polygon_area(ring), 1000.0, 1e-9);  // 100 m x 10 m parallelogram
  const std::string clockwise = "[[0,0],[0,40],[100,40],[100,20],[0,0]]";
  const geology::CrossSection cw = geology::parse_cross_section(
      collection(polygon("box", "box", clockwise) + "," + polygon("all", "layer", clockwise)),
      "cw.geojson");
  EXPECT_NEAR(geology::polygon_area(cw.box().points), 100 * 40 - 0.5 * 100 * 20, 1e-9);
  // Points: inside a layer, on the shared edge (the first layer that covers it), outside.
  EXPECT_EQ(cs.layer_at(Vec2(50, 12)), 0);
  EXPECT_EQ(cs.layer_at(Vec2(50, 25)), 1);
  EXPECT_EQ(cs.layer_at(Vec2(50, 20)), 0);
  EXPECT_EQ(cs.layer_at(Vec2(50, 5)), -1);
  EXPECT_NEAR(geology::distance_to_ring(ring, Vec2(50, 15)), 5 * std::cos(std::atan(0.2)), 1e-9);
}

TEST(CrossSection, AcceptsAltitudesRepeatedPointsAndMetreUnits) {
  const std::string sr = "[[0,0,5],[50,10,5],[50,10,5],[100,20,5]]";  // z ignored, repeat dropped
  const geology::CrossSection cs = geology::parse_cross_section(
      collection(polygon("box", "box", kBox) + "," + polygon("all", "layer", kBox) + "," +
                     line("SR", "rupture_surface", sr),
                 R"("units": "m", "crs": {"type": "name", "properties": {"name": "local"}}, )"),
      "z.geojson");
  EXPECT_EQ(cs.find("SR")->points.size(), 3u);
}

TEST(CrossSection, ReportsEachFeatureProblemWithItsName) {
  const std::string open_ring = "[[0,0],[100,20],[100,40],[0,40]]";
  const std::string bow_tie = "[[0,0],[100,40],[100,0],[0,40],[0,0]]";
  const std::string features =
      polygon("box", "box", kBox) + "," + polygon("lower", "layer", open_ring) + "," +
      polygon("upper", "layer", bow_tie) + "," + line("SR", "rupture_surface", "[[0,0],[100,20]]") +
      "," + line("SR", "frontal_buttress", "[[100,20],[100,40]]") + "," +
      line("zigzag", "boundary", "[[0,0],[10,10],[10,0],[0,10]]") + "," +
      line("single", "boundary", "[[0,0],[0,0]]") + "," + line("slab", "layer", "[[0,0],[1,1]]") +
      "," + polygon("sr2", "rupture_surface", kBox) + "," + line("x", "fault", "[[0,0],[1,1]]") +
      "," + R"({"type": "Feature", "properties": {"name": "norole"}, "geometry": )" +
      R"({"type": "LineString", "coordinates": [[0,0],[1,1]]}})" + "," +
      line("far", "boundary", "[[0,0],[2e7,0]]") + "," + line("bad", "boundary", "[[0,0],[1]]") +
      "," + R"({"type": "Feature", "properties": {"role": "boundary"}, "geometry": )" +
      R"({"type": "LineString", "coordinates": [[0,0],[1,1]]}})" + "," +
      polygon("holes", "layer", kBox + "," + "[[10,30],[20,30],[20,35],[10,30]]");
  const auto p = problems(collection(features));
  const std::string all = joined(p);
  EXPECT_TRUE(contains(p, "features[1] 'lower': the polygon is open")) << all;
  EXPECT_TRUE(contains(p, "features[2] 'upper': the polygon's boundary crosses itself at (50, 20)"))
      << all;
  EXPECT_TRUE(contains(p, "features[4] 'SR': the name 'SR' is used twice (first by features[3])"))
      << all;
  EXPECT_TRUE(contains(p, "features[5] 'zigzag': the line crosses itself")) << all;
  EXPECT_TRUE(contains(p, "features[6] 'single': a line needs at least two distinct points"))
      << all;
  EXPECT_TRUE(contains(p, "features[7] 'slab': role 'layer' needs a Polygon, not a LineString"))
      << all;
  EXPECT_TRUE(contains(p, "features[8] 'sr2': role 'rupture_surface' needs a LineString")) << all;
  EXPECT_TRUE(contains(p, "features[9] 'x': unknown role 'fault' (one of: box, layer,")) << all;
  EXPECT_TRUE(contains(p, "features[10] 'norole': has no \"role\"")) << all;
  EXPECT_TRUE(contains(p, "features[11] 'far': line position 1 (2e+07, 0) is out of range")) << all;
  EXPECT_TRUE(contains(p, "features[12] 'bad': line position 1 is not [x, y]")) << all;
  EXPECT_TRUE(contains(p, "features[13]: has no \"name\"")) << all;
  EXPECT_TRUE(contains(p, "features[14] 'holes': the polygon has 1 hole(s)")) << all;
  EXPECT_EQ(p.size(), 13u) << all;
}

TEST(CrossSection, ReportsProblemsBetweenFeatures) {
  // A layer partly outside the box, two overlapping layers, a wall line leaving the box.
  const std::string tall = "[[0,0],[100,20],[100,50],[0,50],[0,0]]";
  auto p =
      problems(collection(polygon("box", "box", kBox) + "," + polygon("lower", "layer", kLower) +
                          "," + polygon("high", "layer", tall) + "," +
                          line("SR", "rupture_surface", "[[0,0],[100,20],[120,20]]")));
  std::string all = joined(p);
  EXPECT_TRUE(contains(p, "features[2] 'high': the layer is not inside the box 'box': 1000 m²"))
      << all;
  EXPECT_TRUE(contains(p, "features[2] 'high': the layer overlaps layer 'lower' by 1000 m²"))
      << all;
  EXPECT_TRUE(contains(p,
                       "features[3] 'SR': the wall line leaves the box 'box': it passes 20 m "
                       "outside at (120, 20)"))
      << all;
  EXPECT_EQ(p.size(), 3u) << all;

  p = problems(collection(line("SR", "rupture_surface", "[[0,0],[1,1]]")));
  all = joined(p);
  EXPECT_TRUE(contains(p, "features: no feature has role \"box\"")) << all;
  EXPECT_TRUE(contains(p, "features: no feature has role \"layer\"")) << all;
  p = problems(collection(polygon("b1", "box", kBox) + "," + polygon("b2", "box", kBox) + "," +
                          polygon("l", "layer", kLower)));
  EXPECT_TRUE(contains(p, "features: more than one box: 'b1', 'b2'")) << joined(p);
}

TEST(CrossSection, RejectsFilesThatAreNotMetricFeatureCollections) {
  auto p = problems("{\"type\": \"FeatureCollection\",\n \"features\": [\n  {\"type\": }\n]}");
  ASSERT_EQ(p.size(), 1u);
  try {
    geology::parse_cross_section(
        "{\"type\": \"FeatureCollection\",\n \"features\": [\n {\"type\": }]}", "s.geojson");
    FAIL() << "no error";
  } catch (const InputError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].line, 3);
    EXPECT_NE(e.diagnostics()[0].message.find("not valid JSON"), std::string::npos)
        << e.diagnostics()[0].message;
  }
  p = problems(R"({"type": "Feature", "features": []})");
  EXPECT_TRUE(contains(p, "type: the file must be a GeoJSON FeatureCollection")) << joined(p);
  p = problems(R"({"type": "FeatureCollection"})");
  EXPECT_TRUE(contains(p, "features: missing or not an array")) << joined(p);
  p = problems(collection(valid_features(), R"("units": "ft", )"));
  EXPECT_TRUE(contains(p, "units: must be \"m\"")) << joined(p);
  p = problems(collection(
      valid_features(),
      R"("crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}}, )"));
  EXPECT_TRUE(contains(p, "crs: is a geographic (longitude, latitude) system")) << joined(p);
}

TEST(CrossSection, MissingFileNamesTheFile) {
  try {
    geology::read_cross_section("/nonexistent/slope.geojson");
    FAIL() << "no error";
  } catch (const InputError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].file, "/nonexistent/slope.geojson");
    EXPECT_NE(e.diagnostics()[0].message.find("cannot open"), std::string::npos);
  }
}

TEST(CrossSection, ShippedSectionsAreValidAndFillWithDisks) {
  // Every cross-section under input/ parses; the monoclines have their five layers on SR,
  // BF and SS, and the reduced one, filled by the deposition (d in [1, 4] m, the thesis's),
  // holds about the 2 000 disks of the reduced landslide scene.
  namespace fs = std::filesystem;
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(TALUS_SOURCE_DIR) / "input")) {
    if (e.path().extension() != ".geojson") continue;
    SCOPED_TRACE(e.path().string());
    const geology::CrossSection cs = geology::read_cross_section(e.path().string());
    ++n;
    if (e.path().filename().string().rfind("monocline", 0) != 0) continue;
    EXPECT_EQ(cs.layers().size(), 5u);
    for (const char* name : {"SR", "BF", "SS"}) EXPECT_NE(cs.find(name), nullptr) << name;
  }
  EXPECT_GE(n, 2);

  const geology::CrossSection small = geology::read_cross_section(
      (fs::path(TALUS_SOURCE_DIR) / "input/landslide/monocline_small.geojson").string());
  // The layers' union: from the first layer's lower corners to the last layer's upper ones.
  const auto layers = small.layers();
  const auto& first = layers.front()->points;
  const auto& last = layers.back()->points;
  prep::DepositionSpec spec;
  spec.polygon = {first[0], first[1], last[2], last[3]};
  std::uint64_t s = 11;
  for (int k = 0; k < 5000; ++k) {  // d uniform by volume fraction in [1, 4] m
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const Real u = static_cast<Real>(z >> 11) * 0x1.0p-53;
    spec.radii.push_back(0.5 / (1.0 - u * (1.0 - 0.25)));
  }
  spec.until_full = true;
  const prep::DepositionResult res = prep::deposit(spec);
  std::printf("monocline_small: %zu disks deposited\n", res.centres.size());
  EXPECT_GT(res.centres.size(), 1500u);
  EXPECT_LT(res.centres.size(), 3000u);
  int outside = 0;
  for (const Vec2& c : res.centres)
    if (small.layer_at(c) < 0) ++outside;
  EXPECT_EQ(outside, 0);
}

TEST(CrossSection, LayersOutlineIsTheUnionWithoutCollinearCorners) {
  const auto cs = talus::geology::read_cross_section(std::string(TALUS_SOURCE_DIR) +
                                                     "/input/landslide/monocline_small.geojson");
  const std::vector<talus::Vec2> ring = cs.layers_outline();
  // Five layers stacked on SR and BF under the free surface: the head's top and bottom, the
  // SR-BF kink, the BF-surface tip. The interfaces' ends on the head and on BF are not corners.
  ASSERT_EQ(ring.size(), 4u);
  double layers = 0;
  for (const auto* f : cs.layers()) layers += talus::geology::polygon_area(f->points);
  EXPECT_GT(talus::geology::polygon_area(ring), 0);  // counter-clockwise
  EXPECT_NEAR(talus::geology::polygon_area(ring), layers, 1e-7 * layers);
  // Every layer corner in the outline, or on it to the written coordinates' micrometre.
  for (const auto* f : cs.layers())
    for (const auto& p : f->points)
      EXPECT_TRUE(talus::geology::polygon_covers(ring, p) ||
                  talus::geology::distance_to_ring(ring, p) < 1e-5)
          << p.transpose();
  // Two layers that do not touch are two regions: refused, naming the file.
  const std::string apart = R"({"type": "FeatureCollection", "features": [
    {"type": "Feature", "properties": {"name": "box", "role": "box"}, "geometry": {"type": "Polygon",
     "coordinates": [[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]]}},
    {"type": "Feature", "properties": {"name": "A", "role": "layer"}, "geometry": {"type": "Polygon",
     "coordinates": [[[0, 0], [4, 0], [4, 2], [0, 2], [0, 0]]]}},
    {"type": "Feature", "properties": {"name": "B", "role": "layer"}, "geometry": {"type": "Polygon",
     "coordinates": [[[6, 0], [10, 0], [10, 2], [6, 2], [6, 0]]]}}]})";
  const auto two = talus::geology::parse_cross_section(apart, "apart.geojson");
  try {
    (void)two.layers_outline();
    FAIL() << "two separate layers accepted";
  } catch (const talus::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("apart.geojson"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("2 region(s)"), std::string::npos) << e.what();
  }
}
