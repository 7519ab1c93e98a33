// Prepared slope files: what is written is read back, and a file that is not a consistent
// slope is refused naming the file and the problem.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "talus/core/error.hpp"
#include "talus/prep/slope_file.hpp"

namespace {

namespace fs = std::filesystem;
using talus::Vec2;
using talus::prep::PreparedSlope;

PreparedSlope small_slope() {
  PreparedSlope s;
  s.position = {Vec2(1, 1), Vec2(3, 1.5), Vec2(2, 3)};
  s.radius = {0.5, 0.75, 1.0};
  s.layer = {0, 0, 1};
  s.layer_names = {"L1", "L2"};
  s.layer_materials = {"sand", "clay"};
  s.layer_density = {2600, 2400};
  s.layer_disks = {2, 1};
  s.layer_bonds = {1, 0};
  s.walls = {{"SR", "rupture_surface", "sr", {Vec2(0, 0), Vec2(10, -2)}},
             {"head", "boundary", "rock", {Vec2(0, 0), Vec2(0, 5), Vec2(0.5, 9)}}};
  s.gravity = Vec2(0, -9.81);
  s.cross_section = "x/section.geojson";
  s.cross_section_text = "{\"type\": \"FeatureCollection\"}\n";
  s.packing_fraction = 0.83;
  s.coordination = 3.4;
  s.coordination_nonrattler = 3.6;
  s.interlayer_contacts = 1;
  s.wall_bonds = 2;
  s.settling_steps = 321;
  s.settling_time = 0.642;
  s.preparation = "[slope]\nd_min = 1.0\n";
  s.talus_version = "test";
  return s;
}

fs::path temp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("talus_slope_file_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

}  // namespace

TEST(SlopeFile, WhatIsWrittenIsReadBack) {
  const PreparedSlope s = small_slope();
  const fs::path p = temp("round.h5");
  talus::prep::write_slope(p.string(), s);
  EXPECT_FALSE(fs::exists(p.string() + ".tmp"));
  const PreparedSlope r = talus::prep::read_slope(p.string());
  EXPECT_EQ(r.position, s.position);
  EXPECT_EQ(r.radius, s.radius);
  EXPECT_EQ(r.layer, s.layer);
  EXPECT_EQ(r.layer_names, s.layer_names);
  EXPECT_EQ(r.layer_materials, s.layer_materials);
  EXPECT_EQ(r.layer_density, s.layer_density);
  EXPECT_EQ(r.layer_disks, s.layer_disks);
  EXPECT_EQ(r.layer_bonds, s.layer_bonds);
  ASSERT_EQ(r.walls.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(r.walls[k].name, s.walls[k].name);
    EXPECT_EQ(r.walls[k].role, s.walls[k].role);
    EXPECT_EQ(r.walls[k].material, s.walls[k].material);
    EXPECT_EQ(r.walls[k].points, s.walls[k].points);
  }
  EXPECT_EQ(r.gravity, s.gravity);
  EXPECT_EQ(r.cross_section, s.cross_section);
  EXPECT_EQ(r.cross_section_text, s.cross_section_text);
  EXPECT_EQ(r.packing_fraction, s.packing_fraction);
  EXPECT_EQ(r.interlayer_contacts, 1);
  EXPECT_EQ(r.wall_bonds, 2);
  EXPECT_EQ(r.settling_steps, 321);
  EXPECT_EQ(r.preparation, s.preparation);
  fs::remove(p);
}

TEST(SlopeFile, InconsistentFilesAreRefusedNamingTheProblem) {
  const auto refused = [](const PreparedSlope& s, const std::string& what) {
    const fs::path p = temp("bad.h5");
    talus::prep::write_slope(p.string(), s);
    try {
      (void)talus::prep::read_slope(p.string());
      ADD_FAILURE() << "accepted a slope with " << what;
    } catch (const talus::InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(p.string()), std::string::npos) << m;
      EXPECT_NE(m.find("not a valid talus prepared slope"), std::string::npos) << m;
      EXPECT_NE(m.find(what), std::string::npos) << m;
    }
    fs::remove(p);
  };
  PreparedSlope s = small_slope();
  s.layer[2] = 7;
  refused(s, "disk 2 has layer 7 (the file has 2)");
  s = small_slope();
  s.radius[1] = 0;
  refused(s, "disk 1 has a non-finite position or a radius <= 0");
  s = small_slope();
  s.walls[0].points.resize(1);
  refused(s, "wall 'SR' has fewer than 2 points");
  s = small_slope();
  s.layer_density[1] = -1;
  refused(s, "a layer density is not > 0");
  // Coincident disks (no contact normal): checked as in a prepared sample, both named.
  s = small_slope();
  s.position[2] = s.position[0];
  refused(s, "disks 0 and 2 have the same centre");
  // Not a slope at all; no file.
  const fs::path other = temp("other.h5");
  std::ofstream(other) << "not hdf5";
  EXPECT_THROW((void)talus::prep::read_slope(other.string()), talus::InputError);
  EXPECT_THROW((void)talus::prep::read_slope(temp("missing.h5").string()), talus::InputError);
  fs::remove(other);
}
