// talus prepare on the landslide's small slope (input/landslide_small.toml), end to end: the
// slope deposited into the layers of its cross-section, settled under gravity and cemented, at
// one and two ranks; and the [slope] scene's input errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>

#include "json_field.hpp"
#include "shell.hpp"
#include "talus/geology/cross_section.hpp"
#include "talus/prep/slope_file.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::kMpi;
using talus_test::Result;
using talus_test::shell;

const std::string kTalus = TALUS_BINARY;
const std::string kScene = std::string(TALUS_SOURCE_DIR) + "/input/landslide_small.toml";
const std::string kSection =
    std::string(TALUS_SOURCE_DIR) + "/input/landslide/monocline_small.geojson";

using talus_test::read_file;

using talus_test::json_number;

Result prepare(const fs::path& dir, int ranks, const std::string& extra = "",
               const std::string& scene = kScene) {
  return shell("cd " + dir.string() + " && " + kMpi + "-n " + std::to_string(ranks) + " " + kTalus +
               " prepare " + scene + " " + extra);
}

/// The small slope's scene with its first `from` replaced by `to`, written as `dir`/`name` beside
/// a copy of its cross-section; returns its path.
std::string write_variant(const fs::path& dir, const std::string& name, const std::string& from,
                          const std::string& to) {
  std::string t = read_file(kScene);
  const auto at = t.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) t.replace(at, from.size(), to);
  fs::create_directories(dir / "landslide");
  fs::copy_file(kSection, dir / "landslide" / "monocline_small.geojson",
                fs::copy_options::overwrite_existing);
  std::ofstream(dir / name) << t;
  return (dir / name).string();
}

/// The small slope's scene in `dir` with SR at its peak strength, bonded to the layers as the
/// full slope's input/landslide.toml has it (the shipped small scene has SR at its residual
/// strength): the preparation then measures both lines' strength.
std::string peak_sr_scene(const fs::path& dir) {
  const std::string sr = "b = \"SR\"\nfriction = 0.3\n";
  return write_variant(dir, "landslide_small.toml", sr, sr + "bond_strength = 2.0e5\n");
}

/// Checks a prepared small slope against the geometry and the laws of its scene.
void check_slope(const talus::prep::PreparedSlope& s) {
  const auto cs = talus::geology::read_cross_section(kSection);
  const std::size_t n = s.radius.size();
  ASSERT_GT(n, 1500u);
  // Every disk inside the box (centre in it, at least its radius from its outline up to the
  // solver's penetrations), no two disks overlapping by more than that (rigid contacts at the
  // residual tolerance 1e-4: measured 0.79 mm at most, 1.6e-3 r_min).
  const auto& box = cs.features().front().points;  // the box is the first feature
  ASSERT_EQ(cs.features().front().role, talus::geology::Role::box);
  double r_min = 1e30;
  for (double r : s.radius) r_min = std::min(r_min, r);
  const double tol = 2e-3 * r_min;
  int outside = 0, overlaps = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (!talus::geology::polygon_covers(box, s.position[k]) ||
        talus::geology::distance_to_ring(box, s.position[k]) < s.radius[k] - tol)
      ++outside;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if ((s.position[i] - s.position[j]).norm() < s.radius[i] + s.radius[j] - tol) ++overlaps;
  EXPECT_EQ(outside, 0);
  EXPECT_EQ(overlaps, 0);
  // Dense in the bulk after settling.
  EXPECT_GE(s.packing_fraction, 0.80);
  // Layers and their materials ([slope.layers]); a disk's layer is where it was deposited,
  // which is where it rests (settling moves disks by far less than a diameter).
  ASSERT_EQ(s.layer_names, (std::vector<std::string>{"L1", "L2", "L3", "L4", "L5"}));
  EXPECT_EQ(s.layer_materials, s.layer_names);
  std::size_t same = 0;
  std::int64_t counted = 0;
  for (std::size_t k = 0; k < n; ++k) same += cs.layer_at(s.position[k]) == s.layer[k] ? 1 : 0;
  EXPECT_GE(static_cast<double>(same), 0.99 * static_cast<double>(n));
  for (std::size_t l = 0; l < 5; ++l) {
    EXPECT_GT(s.layer_disks[l], 100) << s.layer_names[l];
    EXPECT_GT(s.layer_bonds[l], s.layer_disks[l] / 2) << s.layer_names[l];  // cemented
    counted += s.layer_disks[l];
  }
  EXPECT_EQ(counted, static_cast<std::int64_t>(n));
  // The layers touch, but no bond joins two of them (their laws have no bond strength).
  EXPECT_GT(s.interlayer_contacts, 100);
  EXPECT_EQ(s.interlayer_bonds, 0);
  EXPECT_GT(s.wall_bonds, 50);  // bonded to SR and BF (bond strength on those lines)
  // The wall lines of the cross-section, with their materials.
  ASSERT_EQ(s.walls.size(), 5u);
  EXPECT_EQ(s.walls[0].name, "SR");
  EXPECT_EQ(s.walls[0].role, "rupture_surface");
  EXPECT_EQ(s.walls[3].material, "rock");
}

}  // namespace

TEST(SlopeCli, SmallSlopeSettlesToRestCementedByLayerAtOneAndTwoRanks) {
  // With SR at its peak (bonded), so that both lines' strength is measured.
  talus::prep::PreparedSlope at[2];
  std::string summary[2];
  for (int ranks : {1, 2}) {
    const fs::path dir = talus_test::scratch("slope", "ranks" + std::to_string(ranks));
    const Result p = prepare(dir, ranks, "", peak_sr_scene(dir));
    ASSERT_EQ(p.status, 0) << p.output;
    EXPECT_NE(p.output.find("settled in"), std::string::npos) << p.output;
    EXPECT_NE(p.output.find("  hold  step 500/500"), std::string::npos) << "no progress\n"
                                                                        << p.output;
    EXPECT_NE(p.output.find(": stable"), std::string::npos) << p.output;
    const fs::path file = dir / "prepared" / "landslide_small.slope.h5";
    ASSERT_TRUE(fs::exists(file)) << p.output;
    EXPECT_TRUE(fs::exists(dir / "prepared" / "landslide_small.slope.settle.h5"));
    summary[ranks - 1] = read_file(dir / "prepared" / "landslide_small.slope.settle.summary.json");
    at[ranks - 1] = talus::prep::read_slope(file.string());
    SCOPED_TRACE("ranks " + std::to_string(ranks));
    check_slope(at[ranks - 1]);
    // At rest: the wall lines carry the weight to 1e-3, the kinetic energy is negligible.
    const std::string& j = summary[ranks - 1];
    EXPECT_LT(json_number(j, "weight_balance"), 1e-3) << j;
    EXPECT_LT(json_number(j, "kinetic_energy_ratio"), 1e-6) << j;
    // The lines' strength from their bonds (eq. 5.1-5.4 with the measured sum l / L): Table
    // 5.2's SR 16.7 deg, 30 kPa and BF 35 deg, 70 kPa, within 10 % (sum l / L of a deposit is
    // not exactly the dense row's 1/2).
    for (const auto& [line, phi, c] :
         {std::tuple{"SR", 16.7, 30e3}, std::tuple{"BF", 35.0, 70e3}}) {
      const std::string anchor = std::string("\"name\": \"") + line + "\"";
      EXPECT_NEAR(json_number(j, "friction_angle_deg", anchor), phi, 0.05) << line << "\n" << j;
      EXPECT_NEAR(json_number(j, "cohesion", anchor), c, 0.1 * c) << line << "\n" << j;
    }
    // Cemented, with the scene's laws, the slope stays where it was bonded.
    EXPECT_NE(j.find("\"stable\": true"), std::string::npos) << j;
    EXPECT_LT(json_number(j, "hold_p99_displacement"), 0.01) << j;
    fs::remove_all(dir);
  }
  // One and two ranks: the same deposit, the same statistics (the settling's NLGS differs at
  // the interface: within a few per cent).
  ASSERT_EQ(at[0].radius.size(), at[1].radius.size());
  EXPECT_EQ(at[0].layer, at[1].layer);
  EXPECT_NEAR(at[0].packing_fraction, at[1].packing_fraction, 0.005);
  EXPECT_NEAR(at[0].coordination, at[1].coordination, 0.05 * at[0].coordination);
  for (std::size_t l = 0; l < 5; ++l)
    EXPECT_NEAR(static_cast<double>(at[0].layer_bonds[l]),
                static_cast<double>(at[1].layer_bonds[l]), 0.03 * at[0].layer_bonds[l]);
}

TEST(SlopeCli, SlopeProblemsAreClearInputErrorsAndWriteNothing) {
  const fs::path dir = talus_test::scratch("slope", "errors");
  const std::string scene_text = read_file(kScene);
  const auto variant = [&](const std::string& name, const std::string& from,
                           const std::string& to) { return write_variant(dir, name, from, to); };
  const auto expect_error = [&](const std::string& scene, const std::string& extra,
                                const std::string& message) {
    const Result r =
        shell("cd " + dir.string() + " && " + kTalus + " prepare " + scene + " " + extra);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir / "prepared")) << r.output;
  };
  const std::string copy = variant("copy.toml", "title", "title");
  expect_error(copy, "--set slope.layers.L3=nosuch", "slope.layers.L3: unknown material 'nosuch'");
  expect_error(copy, "--set slope.layers.L9=L1", "the cross-section has no layer 'L9'");
  expect_error(copy, "--set 'gravity=[0.0,0.0]'", "needs gravity = [0, -g]");
  expect_error(copy, "--set slope.cross_section=nosuch.geojson",
               "cannot open the cross-section file");
  expect_error(variant("no_l5.toml", "L5 = \"L5\"\n", ""), "", "no material for the layer 'L5'");
  expect_error(variant("no_head.toml", "head = \"rock\"\n", ""), "",
               "no material for the wall line 'head'");
  expect_error(
      variant("no_ss_law.toml", "b = \"SS\"\nfriction = 0.2\n", "b = \"SR\"\nfriction = 0.2\n"), "",
      "no [[laws]] entry for the materials 'L1' and 'SS'");
  expect_error(variant("with_walls.toml", "[solver]",
                       "[[walls]]\nname = \"w\"\npoints = [[0.0, 0.0], [1.0, 0.0]]\n"
                       "material = \"rock\"\n\n[solver]"),
               "", "not allowed with [slope]");
  // A cross-section with a problem: its file, feature and message, through the scene.
  {
    std::string geo = read_file(kSection);
    geo.replace(geo.find("\"role\": \"box\""), 13, "\"role\": \"bx\"");
    fs::create_directories(dir / "bad");
    std::ofstream(dir / "bad" / "section.geojson") << geo;
    expect_error(copy, "--set slope.cross_section=bad/section.geojson", "unknown role 'bx'");
  }
  // The landslide before its slope is made: says how to make it.
  Result r = shell("cd " + dir.string() + " && " + kTalus + " run " + copy + " -o out");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("make it first with `talus prepare"), std::string::npos) << r.output;
  // A slope alone is prepared, not run.
  const std::string alone = variant(
      "alone.toml", scene_text.substr(scene_text.find("\n# `talus run` of this scene")), "\n");
  r = shell("cd " + dir.string() + " && " + kTalus + " run " + alone + " -o out");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("a [slope] alone is made with `talus prepare`"), std::string::npos)
      << r.output;
  // `talus check` checks the preparation (and builds the deposit) while the slope is not made.
  r = shell("cd " + dir.string() + " && " + kTalus + " check " + copy);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("protocol 'slope'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not made yet: checking the preparation"), std::string::npos) << r.output;
  // An existing slope is not replaced without --overwrite.
  fs::create_directories(dir / "prepared");
  std::ofstream(dir / "prepared" / "landslide_small.slope.h5") << "mine";
  r = shell("cd " + dir.string() + " && " + kTalus + " prepare " + copy);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("exists"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("pass --overwrite or change slope.file"), std::string::npos) << r.output;
  EXPECT_EQ(read_file(dir / "prepared" / "landslide_small.slope.h5"), "mine");
  fs::remove_all(dir);
}

TEST(SlopeCli, RestartDuringTheHoldGivesTheSameSlope) {
  // Checkpoints every 50 steps, a failure at step 300 (settled at 100, held from then on): the
  // restart loads the hold (the bonds' measures, the scene's laws back in place) and ends as the
  // uninterrupted preparation does.
  const fs::path full = talus_test::scratch("slope", "full"),
                 part = talus_test::scratch("slope", "part");
  ASSERT_EQ(prepare(full, 1).status, 0);
  Result r = shell("cd " + part.string() + " && TALUS_TEST_FAIL_RANK=0 TALUS_TEST_FAIL_STEP=300 " +
                   kTalus + " prepare " + kScene + " --checkpoint-steps 50");
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_FALSE(fs::exists(part / "prepared" / "landslide_small.slope.h5")) << r.output;
  r = shell("cd " + part.string() + " && " + kTalus + " prepare " + kScene + " --restart");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from the checkpoint of step 250"), std::string::npos)
      << r.output;
  const auto a = talus::prep::read_slope((full / "prepared" / "landslide_small.slope.h5").string());
  const auto b = talus::prep::read_slope((part / "prepared" / "landslide_small.slope.h5").string());
  EXPECT_EQ(a.position, b.position);
  EXPECT_EQ(a.layer_bonds, b.layer_bonds);
  EXPECT_EQ(a.wall_bonds, b.wall_bonds);
  EXPECT_EQ(a.packing_fraction, b.packing_fraction);
  const std::string sa = read_file(full / "prepared" / "landslide_small.slope.settle.summary.json");
  const std::string sb = read_file(part / "prepared" / "landslide_small.slope.settle.summary.json");
  for (const char* key : {"hold_max_displacement", "hold_p99_displacement", "hold_rms_speed",
                          "weight_balance", "coordination"})
    EXPECT_EQ(json_number(sa, key), json_number(sb, key)) << key;
  fs::remove_all(full);
  fs::remove_all(part);
}
