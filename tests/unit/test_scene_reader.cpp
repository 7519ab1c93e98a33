// Tests of the TOML scene reader: values, defaults, every kind of validation message, overrides,
// data files and the resolved text.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/protocols/biaxial.hpp"
#include "talus/protocols/preparation.hpp"
#include "talus/protocols/registry.hpp"

namespace {

using talus::Diagnostic;
using talus::InputError;
// The reader with every registered protocol section ([biaxial], [shear]).
using talus::protocols::read_scene;
using talus::protocols::read_scene_string;
namespace fs = std::filesystem;

// A valid scene using most sections. Line numbers matter in some tests: keep it stable.
const std::string kFull = R"(# talus run test.toml
title = "full"
gravity = [0.0, -9.81]

[[materials]]
name = "grain"
density = 2000

[[materials]]
name = "steel"
density = 7800.0

[[laws]]
a = "grain"
b = "grain"
friction = 0.3
rolling_friction = 0.1
bond_strength = 1e5

[[laws]]
a = "steel"
b = "grain"
friction = 0.5

[[disks]]
x = 0.5
y = 0.5
radius = 0.1
material = "grain"
vx = 1.5

[[disks]]
x = 0.8
y = 0.5
radius = 0.1
material = "grain"
omega = 2

[[generate]]
box = [0.1, 0.9, 0.7, 0.95]
count = 20
d_min = 0.01
d_max = 0.02
material = "grain"
seed = 7

[[walls]]
name = "floor"
shape = "segment"
points = [[0.0, 0.0], [1.0, 0.0]]
material = "steel"

[[walls]]
name = "top"
points = [[0.0, 1.0], [1.0, 1.0]]
material = "steel"
mass = 10.0
drive_y = { kind = "pressure", value = 1e6, ramp_time = 0.1 }

[[walls]]
name = "left"
shape = "polyline"
points = [[0.0, 1.0], [0.0, 0.5], [0.0, 0.0]]
material = "steel"
[walls.drive_x]
kind = "velocity"
value = 0.01

[[loads]]
first = 0
last = 1
force = [1.0, 0.0]

[solver]
dt = 2e-4
steps = 100
criterion = "quad"

[bonds]
create = true
at_step = 10

[output]
file = "full.h5"
frame_every = 50
)";

// A small valid scene with one material (so "material" keys may be left out).
const std::string kSmall = R"(title = "small"
[[materials]]
name = "grain"
[[laws]]
a = "grain"
b = "grain"
[solver]
steps = 10
)";

/// The diagnostics of a scene that must be rejected (fails the test when it is accepted).
std::vector<Diagnostic> errors_of(const std::string& text,
                                  const std::vector<std::string>& overrides = {},
                                  const std::string& name = "scene.toml") {
  try {
    read_scene_string(text, name, overrides);
  } catch (const InputError& e) {
    EXPECT_FALSE(e.diagnostics().empty());
    return e.diagnostics();
  }
  ADD_FAILURE() << "scene was accepted but should have been rejected";
  return {};
}

std::string dump(const std::vector<Diagnostic>& d) {
  std::string s;
  for (const auto& x : d) s += "  " + x.format() + "\n";
  return s;
}

/// The diagnostic with this key whose message contains `fragment` (nullptr when none).
const Diagnostic* find(const std::vector<Diagnostic>& d, const std::string& key,
                       const std::string& fragment) {
  for (const auto& x : d) {
    if (x.key == key && x.message.find(fragment) != std::string::npos) return &x;
  }
  return nullptr;
}

/// The 1-based line of the first line of `text` containing `needle`.
int line_of(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  EXPECT_NE(pos, std::string::npos) << needle;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + pos, '\n'));
}

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

/// A scratch folder under the system temporary folder, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    path_ =
        fs::temp_directory_path() /
        ("talus_scene_reader_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p;
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// ---- values and defaults --------------------------------------------------------------------

TEST(SceneReader, ReadsEveryValueOfAFullScene) {
  const auto s = read_scene_string(kFull, "full.toml");
  EXPECT_EQ(s.title, "full");
  EXPECT_EQ(s.source_file, "full.toml");
  EXPECT_DOUBLE_EQ(s.gravity.y(), -9.81);
  ASSERT_EQ(s.materials.size(), 2u);
  EXPECT_DOUBLE_EQ(s.materials[0].density, 2000.0);  // integer accepted for a float
  ASSERT_EQ(s.pair_laws.size(), 2u);
  EXPECT_DOUBLE_EQ(s.pair_laws[0].rolling_friction, 0.1);
  EXPECT_DOUBLE_EQ(s.pair_laws[0].bond_strength, 1e5);
  EXPECT_EQ(s.pair_laws[1].material_a, "steel");
  EXPECT_EQ(s.pair_laws[1].line, line_of(kFull, "a = \"steel\"") - 1);
  ASSERT_EQ(s.disks.size(), 2u);
  EXPECT_DOUBLE_EQ(s.disks[0].velocity.x(), 1.5);
  EXPECT_DOUBLE_EQ(s.disks[1].omega, 2.0);
  ASSERT_EQ(s.disk_generators.size(), 1u);
  EXPECT_EQ(s.disk_generators[0].count, 20);
  EXPECT_DOUBLE_EQ(s.disk_generators[0].y_max, 0.95);
  EXPECT_EQ(s.disk_generators[0].seed, 7u);
  ASSERT_EQ(s.walls.size(), 3u);
  EXPECT_EQ(s.walls[1].name, "top");
  EXPECT_EQ(s.walls[1].shape, talus::scenes::WallSpec::Shape::segment);
  EXPECT_EQ(s.walls[1].drive_y.kind, talus::scenes::AxisDriveSpec::Kind::pressure);
  EXPECT_DOUBLE_EQ(s.walls[1].drive_y.value, 1e6);
  EXPECT_DOUBLE_EQ(s.walls[1].drive_y.ramp_time, 0.1);
  EXPECT_EQ(s.walls[2].shape, talus::scenes::WallSpec::Shape::polyline);
  EXPECT_EQ(s.walls[2].points.size(), 3u);
  EXPECT_EQ(s.walls[2].drive_x.kind, talus::scenes::AxisDriveSpec::Kind::velocity);
  EXPECT_DOUBLE_EQ(s.walls[2].drive_x.value, 0.01);
  ASSERT_EQ(s.loads.size(), 1u);
  EXPECT_EQ(s.loads[0].last, 1);
  EXPECT_DOUBLE_EQ(s.solver.dt, 2e-4);
  EXPECT_EQ(s.solver.steps, 100);
  EXPECT_EQ(s.solver.criterion, "quad");
  EXPECT_TRUE(s.bonds.enabled);
  EXPECT_EQ(s.bonds.at_step, 10);
  EXPECT_EQ(s.output.file, "full.h5");
  EXPECT_EQ(s.output.frame_every, 50);
  EXPECT_FALSE(s.periodic.enabled);
}

TEST(SceneReader, FillsDefaults) {
  const auto s = read_scene_string(kSmall + "[[disks]]\nx = 0\ny = 0\nradius = 1\n", "s.toml");
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_DOUBLE_EQ(s.materials[0].density, 2600.0);
  ASSERT_EQ(s.disks.size(), 1u);
  EXPECT_EQ(s.disks[0].material, "grain");  // the only material
  EXPECT_DOUBLE_EQ(s.disks[0].angle, 0.0);
  const auto& law = s.pair_laws.at(0);
  EXPECT_DOUBLE_EQ(law.friction, 0.0);
  EXPECT_DOUBLE_EQ(law.bond_create_gap, 0.02);
  EXPECT_DOUBLE_EQ(law.bond_eps_n, 0.02);
  EXPECT_DOUBLE_EQ(law.bond_eps_t, 0.02);
  EXPECT_DOUBLE_EQ(s.solver.dt, 1e-4);
  EXPECT_DOUBLE_EQ(s.solver.theta, 0.5);
  EXPECT_DOUBLE_EQ(s.solver.tolerance, 1e-4);
  EXPECT_EQ(s.solver.criterion, "residual");  // a new scene bounds the law residual
  EXPECT_DOUBLE_EQ(s.solver.residual_guard, 1e-3);
  EXPECT_EQ(s.solver.max_sweeps, 10000);
  EXPECT_EQ(s.solver.order, "fixed");
  EXPECT_EQ(s.solver.kernel, "auto");
  EXPECT_DOUBLE_EQ(s.solver.relaxation, 1.0);
  EXPECT_LT(s.solver.alert_distance, 0.0);
  EXPECT_EQ(s.output.file, "talus.h5");
  EXPECT_EQ(s.output.frame_every, 100);
  EXPECT_EQ(s.output.observables_every, 1);
  EXPECT_FALSE(s.bonds.enabled);
  EXPECT_TRUE(s.gravity.isZero());
}

TEST(SceneReader, DefaultsForWallsAndGenerators) {
  const auto s = read_scene_string(kSmall +
                                       "[[generate]]\nbox = [0, 1, 0, 1]\ncount = 5\nd_min = 0.1\n"
                                       "[[walls]]\nshape = \"line\"\npoints = [[0, 0]]\n",
                                   "s.toml");
  const auto& g = s.disk_generators.at(0);
  EXPECT_DOUBLE_EQ(g.d_max, 0.1);  // monodisperse when d_max is left out
  EXPECT_EQ(g.distribution, "uniform_volume");
  EXPECT_EQ(g.seed, 1u);
  EXPECT_EQ(g.max_attempts, 1000);
  const auto& w = s.walls.at(0);
  EXPECT_EQ(w.name, "wall_0");
  EXPECT_EQ(w.normal, talus::Vec2(0, 1));
  EXPECT_EQ(w.drive_x.kind, talus::scenes::AxisDriveSpec::Kind::fixed);
  EXPECT_EQ(w.material, "grain");
}

TEST(SceneReader, LineWallNormalIsNormalised) {
  const auto s = read_scene_string(
      kSmall + "[[walls]]\nshape = \"line\"\npoints = [[0, 0]]\nnormal = [0, -3]\n", "s.toml");
  EXPECT_DOUBLE_EQ(s.walls.at(0).normal.y(), -1.0);
}

// ---- unknown keys and types -----------------------------------------------------------------

TEST(SceneReader, UnknownKeyWithSuggestionAndLine) {
  const std::string text = replace(kFull, "friction = 0.5", "frction = 0.5");
  const auto d = errors_of(text);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].file, "scene.toml");
  EXPECT_EQ(d[0].key, "laws.1.frction");
  EXPECT_EQ(d[0].line, line_of(text, "frction"));
  EXPECT_EQ(d[0].message, "unknown key 'frction' (did you mean 'friction'?)");
}

TEST(SceneReader, UnknownKeysAtEveryLevel) {
  std::string text = replace(kFull, "[solver]\n", "[solver]\nsteps_max = 3\n");
  text = replace(text, "kind = \"velocity\"", "kind = \"velocity\"\nramp_tme = 1.0");
  text += "[[wals]]\nname = \"x\"\n";
  const auto d = errors_of(text);
  EXPECT_EQ(d.size(), 3u) << dump(d);
  EXPECT_TRUE(find(d, "solver.steps_max", "unknown key 'steps_max'")) << dump(d);
  EXPECT_TRUE(find(d, "walls.2.drive_x.ramp_tme", "did you mean 'ramp_time'?")) << dump(d);
  EXPECT_TRUE(find(d, "wals", "did you mean 'walls'?")) << dump(d);
  // A key that resembles nothing gets no suggestion.
  const auto e = errors_of(kSmall + "zzzzzzzz = 1\n");
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].message, "unknown key 'zzzzzzzz'");
}

TEST(SceneReader, WrongTypes) {
  std::string text = replace(kFull, "dt = 2e-4", "dt = \"small\"");
  text = replace(text, "steps = 100", "steps = 100.5");
  text = replace(text, "create = true", "create = 1");
  text = replace(text, "gravity = [0.0, -9.81]", "gravity = [0.0, \"down\"]");
  text = replace(text, "name = \"floor\"", "name = 3");
  const auto d = errors_of(text);
  EXPECT_EQ(d.size(), 5u) << dump(d);
  const Diagnostic* dt = find(d, "solver.dt", "expected a number, got a string");
  ASSERT_TRUE(dt) << dump(d);
  EXPECT_EQ(dt->line, line_of(text, "dt = \"small\""));
  EXPECT_TRUE(find(d, "solver.steps", "expected an integer, got a floating-point number"))
      << dump(d);
  EXPECT_TRUE(find(d, "bonds.create", "expected a boolean")) << dump(d);
  EXPECT_TRUE(find(d, "gravity", "expected an array of 2 numbers")) << dump(d);
  EXPECT_TRUE(find(d, "walls.0.name", "expected a string, got an integer")) << dump(d);
}

TEST(SceneReader, SectionOfTheWrongKind) {
  const auto d = errors_of(replace(kSmall, "[[materials]]", "[materials]"));
  EXPECT_TRUE(find(d, "materials", "expected an array of tables ([[materials]] sections)"))
      << dump(d);
  const auto e = errors_of("output = 3\n" + kSmall);
  EXPECT_TRUE(find(e, "output", "expected a table, got an integer")) << dump(e);
}

TEST(SceneReader, TomlSyntaxErrorHasItsLine) {
  const auto d = errors_of(kSmall + "dt = = 3\n");
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].line, 9);
  EXPECT_NE(d[0].message.find("TOML syntax error"), std::string::npos);
}

// ---- ranges ---------------------------------------------------------------------------------

struct RangeCase {
  std::string override_text;  ///< applied to kFull with --set
  std::string key;
  std::string fragment;
};

class SceneReaderRange : public ::testing::TestWithParam<RangeCase> {};

TEST_P(SceneReaderRange, IsRejectedWithItsKey) {
  const RangeCase& c = GetParam();
  const auto d = errors_of(kFull, {c.override_text});
  const Diagnostic* hit = find(d, c.key, c.fragment);
  EXPECT_TRUE(hit) << c.override_text << " gave:\n" << dump(d);
  // A message about the overridden value itself names "--set" as its file.
  if (hit && c.override_text.rfind(hit->key + "=", 0) == 0) {
    EXPECT_EQ(hit->file, "--set");
    EXPECT_EQ(hit->line, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllRanges, SceneReaderRange,
    ::testing::Values(
        RangeCase{"materials.0.density=0", "materials.0.density", "must be > 0 (got 0)"},
        RangeCase{"disks.0.radius=-0.1", "disks.0.radius", "must be > 0"},
        RangeCase{"laws.0.friction=-0.1", "laws.0.friction", "must be >= 0"},
        RangeCase{"laws.0.rolling_friction=-1", "laws.0.rolling_friction", "must be >= 0"},
        RangeCase{"laws.0.restitution_n=1.5", "laws.0.restitution_n", "must be in [0, 1]"},
        RangeCase{"laws.0.restitution_t=-0.5", "laws.0.restitution_t", "must be in [0, 1]"},
        RangeCase{"laws.0.restitution_r=2", "laws.0.restitution_r", "must be in [0, 1]"},
        RangeCase{"laws.0.bond_strength=-1", "laws.0.bond_strength", "must be >= 0"},
        RangeCase{"laws.0.residual_adhesion=-1", "laws.0.residual_adhesion", "must be >= 0"},
        RangeCase{"laws.0.bond_eps_n=0", "laws.0.bond_eps_n", "must be > 0"},
        RangeCase{"laws.0.bond_eps_t=-1", "laws.0.bond_eps_t", "must be > 0"},
        RangeCase{"solver.dt=0", "solver.dt", "must be > 0"},
        RangeCase{"solver.dt=nan", "solver.dt", "expected a finite number"},
        RangeCase{"solver.theta=0.4", "solver.theta", "must be in [0.5, 1]"},
        RangeCase{"solver.theta=1.01", "solver.theta", "must be in [0.5, 1]"},
        RangeCase{"solver.tolerance=0", "solver.tolerance", "must be > 0"},
        RangeCase{"solver.max_sweeps=0", "solver.max_sweeps", "must be >= 1"},
        RangeCase{"solver.min_sweeps=20000", "solver.min_sweeps", "must be <= max_sweeps"},
        RangeCase{"solver.check_every=0", "solver.check_every", "must be >= 1"},
        RangeCase{"solver.relaxation=2", "solver.relaxation", "must be in (0, 2)"},
        RangeCase{"solver.relaxation=0", "solver.relaxation", "must be in (0, 2)"},
        RangeCase{"solver.criterion=\"sum-n\"", "solver.criterion", "did you mean 'sum_n'?"},
        RangeCase{"solver.order=\"random\"", "solver.order",
                  "expected one of \"fixed\", \"shuffled\""},
        RangeCase{"solver.kernel=\"fast\"", "solver.kernel", "expected one of \"auto\", \"full\""},
        RangeCase{"solver.steps=-1", "solver.steps", "must be >= 0"},
        RangeCase{"solver.duration=-1", "solver.duration", "must be >= 0"},
        RangeCase{"generate.0.d_min=0", "generate.0.d_min", "must be > 0"},
        RangeCase{"generate.0.d_max=0.005", "generate.0.d_max", "must be >= d_min"},
        RangeCase{"generate.0.count=-1", "generate.0.count", "must be in [0, 100000000]"},
        RangeCase{"generate.0.count=1000000000", "generate.0.count", "must be in [0, 100000000]"},
        RangeCase{"generate.0.count=90000000", "generate.0.count", "cannot fit: 90000000 disks"},
        RangeCase{"generate.0.d_min=1e-320", "generate.0.d_min", "must be >= 1e-100"},
        RangeCase{"generate.0.box=[1, 0, 0, 1]", "generate.0.box", "x_min < x_max"},
        RangeCase{"generate.0.box=[0, 1, 1, 1]", "generate.0.box", "y_min < y_max"},
        RangeCase{"generate.0.box=[0, 1, 1]", "generate.0.box", "array of 4 numbers"},
        RangeCase{"generate.0.distribution=\"normal\"", "generate.0.distribution",
                  "expected one of"},
        RangeCase{"generate.0.seed=-3", "generate.0.seed", "must be >= 0"},
        RangeCase{"periodic={x_min=1.0, x_max=1.0}", "periodic.x_max", "must be > x_min"},
        RangeCase{"parallel.imbalance_threshold=0.5", "parallel.imbalance_threshold",
                  "must be >= 1"},
        RangeCase{"parallel.check_every=0", "parallel.check_every", "must be >= 1"},
        RangeCase{"output.frame_every=-1", "output.frame_every", "must be >= 0"},
        RangeCase{"output.observables_every=0", "output.observables_every", "must be >= 1"},
        RangeCase{"output.file=\"\"", "output.file", "must not be empty"},
        RangeCase{"output.file=\"../x.h5\"", "output.file",
                  "must be a file name inside the output folder"},
        RangeCase{"output.file=\"/tmp/x.h5\"", "output.file",
                  "must be a file name inside the output folder"},
        RangeCase{"output.file=\"sub/x.h5\"", "output.file", "without folders, got 'sub/x.h5'"},
        RangeCase{"output.file=\"..\"", "output.file", "must be a file name"},
        RangeCase{"walls.0.points=[[0, 0]]", "walls.0.points",
                  "a 'segment' wall needs exactly 2 points"},
        RangeCase{"walls.2.points=[[0, 0]]", "walls.2.points",
                  "a 'polyline' wall needs at least 2 points"},
        RangeCase{"walls.0.shape=\"line\"", "walls.0.points",
                  "a 'line' wall needs exactly 1 point"},
        RangeCase{"walls.0.points=[[0, 0], [0, 0]]", "walls.0.points", "degenerate segment"},
        RangeCase{"walls.0.points=[[0, 0], [1, 0], 3]", "walls.0.points.2", "a point [x, y]"},
        RangeCase{"walls.0.shape=\"circle\"", "walls.0.shape", "expected one of"},
        RangeCase{"walls.1.mass=0", "walls.1.mass", "must be > 0"},
        RangeCase{"walls.1.drive_y.kind=\"presure\"", "walls.1.drive_y.kind",
                  "did you mean 'pressure'?"},
        RangeCase{"walls.1.drive_y.ramp_time=-1", "walls.1.drive_y.ramp_time", "must be >= 0"},
        RangeCase{"walls.0.normal=[0, 1]", "walls.0.normal", "only a 'line' wall has a normal"},
        RangeCase{"loads.0.last=22", "loads.0.last", "leaves the scene's disks [0, 22)"},
        RangeCase{"loads.0.first=-1", "loads.0.first", "must be >= 0"},
        RangeCase{"loads.0.first=2", "loads.0.last", "must be >= first"},
        RangeCase{"bonds.at_step=1000", "bonds.at_step", "after the last step"}));

TEST(SceneReader, RangeErrorInTheFileHasItsLine) {
  const std::string text = replace(kFull, "friction = 0.3", "friction = -0.3");
  const auto d = errors_of(text);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].key, "laws.0.friction");
  EXPECT_EQ(d[0].line, line_of(text, "friction = -0.3"));
  EXPECT_EQ(d[0].message, "must be >= 0 (got -0.3)");
}

TEST(SceneReader, RunNeedsStepsOrDuration) {
  const auto d = errors_of(kFull, {"solver.steps=0"});
  EXPECT_TRUE(find(d, "solver", "set steps > 0 or duration > 0")) << dump(d);
  // A duration alone is enough.
  const auto s = read_scene_string(kFull, "x.toml", {"solver.steps=0", "solver.duration=0.5"});
  EXPECT_DOUBLE_EQ(s.solver.duration, 0.5);
  const auto e = errors_of(replace(kSmall, "[solver]\nsteps = 10\n", ""));
  EXPECT_TRUE(find(e, "solver", "steps > 0 or solver.duration > 0")) << dump(e);
  // A registered protocol section says what it needs of the solver: the landslide without
  // [solver] is refused by its own reader (a duration), not by the plain scene's rule.
  const fs::path path = fs::path(TALUS_SOURCE_DIR) / "input" / "landslide_small.toml";
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto from = text.find("\n[solver]\n");
  ASSERT_NE(from, std::string::npos);
  text.erase(from + 1, text.find("\n[", from + 1) - from);
  try {
    read_scene_string(text, path.string());
    ADD_FAILURE() << "a landslide without a duration was accepted";
  } catch (const InputError& err) {
    EXPECT_TRUE(find(err.diagnostics(), "landslide", "needs solver.duration"))
        << dump(err.diagnostics());
    EXPECT_FALSE(find(err.diagnostics(), "solver", "missing")) << dump(err.diagnostics());
  }
}

TEST(SceneReader, DetectionSkinIsWrittenOnlyWhenSet) {
  const auto s = read_scene_string(kFull, "x.toml");
  EXPECT_EQ(s.solver.detection_skin, -1.0);
  EXPECT_EQ(s.resolved_text.find("detection_skin"), std::string::npos);
  const auto t = read_scene_string(kFull, "x.toml", {"solver.detection_skin=0"});
  EXPECT_EQ(t.solver.detection_skin, 0.0);
  EXPECT_NE(t.resolved_text.find("detection_skin = 0"), std::string::npos) << t.resolved_text;
  EXPECT_EQ(read_scene_string(t.resolved_text, "r.toml").solver.detection_skin, 0.0);
}

TEST(SceneReader, ForceDrivenWallNeedsMass) {
  const std::string text = replace(kFull, "mass = 10.0\n", "");
  const auto d = errors_of(text);
  const Diagnostic* hit = find(d, "walls.1.mass", "needs a mass > 0 when drive_y is 'pressure'");
  ASSERT_TRUE(hit) << dump(d);
  EXPECT_EQ(hit->line, line_of(text, "name = \"top\"") - 1);
}

TEST(SceneReader, LineWallChecks) {
  const auto d = errors_of(kSmall +
                           "[[walls]]\nshape = \"line\"\npoints = [[0, 0]]\nnormal = [0, 0]\n"
                           "drive_y = { kind = \"pressure\", value = 1 }\nmass = 1\n");
  EXPECT_TRUE(find(d, "walls.0.normal", "must not be the zero vector")) << dump(d);
  EXPECT_TRUE(find(d, "walls.0.drive_y.kind", "a line has no length")) << dump(d);
}

// ---- references -----------------------------------------------------------------------------

TEST(SceneReader, UnknownMaterial) {
  const std::string text =
      replace(kFull, "material = \"steel\"\nmass", "material = \"stel\"\nmass");
  const auto d = errors_of(text);
  const Diagnostic* hit =
      find(d, "walls.1.material", "unknown material 'stel' (did you mean 'steel'?)");
  ASSERT_TRUE(hit) << dump(d);
  EXPECT_EQ(hit->line, line_of(text, "\"stel\""));
  const auto e = errors_of(kSmall + "[[laws]]\na = \"grain\"\nb = \"sand\"\n");
  EXPECT_TRUE(find(e, "laws.1.b", "unknown material 'sand'")) << dump(e);
}

TEST(SceneReader, MaterialRequiredWhenSeveralExist) {
  const auto d =
      errors_of(replace(kFull, "radius = 0.1\nmaterial = \"grain\"\nvx", "radius = 0.1\nvx"));
  EXPECT_TRUE(find(d, "disks.0.material", "missing required key 'material'")) << dump(d);
}

TEST(SceneReader, DuplicateMaterialAndLaw) {
  std::string text =
      kFull + "[[materials]]\nname = \"grain\"\n[[laws]]\na = \"grain\"\nb = \"steel\"\n";
  const auto d = errors_of(text);
  EXPECT_EQ(d.size(), 2u) << dump(d);
  EXPECT_TRUE(find(d, "materials.2.name", "duplicate material 'grain' (first defined at line 6)"))
      << dump(d);
  EXPECT_TRUE(find(d, "laws.2", "duplicate law for the materials 'grain' and 'steel'")) << dump(d);
}

TEST(SceneReader, MissingLawForDiskWallPair) {
  // Remove the steel-grain law: the disks (grain) touch walls of steel.
  const std::string text =
      replace(kFull, "[[laws]]\na = \"steel\"\nb = \"grain\"\nfriction = 0.5\n", "");
  const auto d = errors_of(text);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].key, "laws");
  EXPECT_NE(d[0].message.find("no [[laws]] entry for the materials 'grain' and 'steel'"),
            std::string::npos)
      << dump(d);
  EXPECT_EQ(d[0].line, line_of(text, "name = \"floor\"") - 1);  // the first steel wall
}

TEST(SceneReader, MissingLawForDiskDiskPair) {
  std::string text = kFull +
                     "[[materials]]\nname = \"sand\"\n[[laws]]\na = \"sand\"\nb = \"sand\"\n"
                     "[[laws]]\na = \"sand\"\nb = \"steel\"\n";
  text = replace(text, "material = \"grain\"\nomega", "material = \"sand\"\nomega");
  const auto d = errors_of(text);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_NE(d[0].message.find("'grain' and 'sand'"), std::string::npos) << dump(d);
}

TEST(SceneReader, LawOverArraysOfMaterialsGivesEveryPairOnce) {
  // a = [sand, clay], b = [sand, clay, steel]: five distinct pairs from one entry (clay-sand
  // once, not twice), each with the entry's parameters.
  const std::string text = kFull +
                           "[[materials]]\nname = \"sand\"\n[[materials]]\nname = \"clay\"\n"
                           "[[laws]]\na = [\"sand\", \"clay\"]\nb = [\"sand\", \"clay\", "
                           "\"steel\"]\nfriction = 0.7\n";
  const auto spec = read_scene_string(text, "t.toml");
  std::vector<std::string> pairs;
  for (const auto& l : spec.pair_laws) {
    if (l.friction != 0.7) continue;
    pairs.push_back(std::min(l.material_a, l.material_b) + "-" +
                    std::max(l.material_a, l.material_b));
  }
  std::sort(pairs.begin(), pairs.end());
  EXPECT_EQ(pairs, (std::vector<std::string>{"clay-clay", "clay-sand", "clay-steel", "sand-sand",
                                             "sand-steel"}));
  // A pair given by an array and by another entry is a duplicate, named.
  const auto d = errors_of(kFull + "[[laws]]\na = [\"grain\", \"steel\"]\nb = \"steel\"\n");
  EXPECT_TRUE(find(d, "laws.2", "duplicate law for the materials 'grain' and 'steel'")) << dump(d);
  // Not names: an empty array, a number in it, an unknown material in it.
  const auto e = errors_of(kFull + "[[laws]]\na = []\nb = \"steel\"\n");
  EXPECT_TRUE(find(e, "laws.2.a", "must be a material name or a non-empty array of them"))
      << dump(e);
  const auto f = errors_of(kFull + "[[laws]]\na = [\"grain\", 3]\nb = \"steel\"\n");
  EXPECT_TRUE(find(f, "laws.2.a", "must be a material name or a non-empty array of them"))
      << dump(f);
  const auto g = errors_of(kFull + "[[laws]]\na = \"steel\"\nb = [\"steel\", \"sant\"]\n");
  EXPECT_TRUE(find(g, "laws.2.b", "unknown material 'sant'")) << dump(g);
}

// ---- files ----------------------------------------------------------------------------------

TEST(SceneReader, MissingSceneFile) {
  const std::string path = "/nonexistent/talus/scene.toml";
  try {
    read_scene(path);
    FAIL() << "accepted a missing file";
  } catch (const InputError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].file, path);
    EXPECT_NE(e.diagnostics()[0].message.find(path), std::string::npos);
  }
}

TEST(SceneReader, MissingDiskFileNamesPathAndKey) {
  TempDir dir;
  const fs::path scene = dir.write("s.toml", kSmall + "[[disk_file]]\npath = \"nope.txt\"\n");
  try {
    read_scene(scene.string());
    FAIL() << "accepted a missing disk file";
  } catch (const InputError& e) {
    const auto& d = e.diagnostics();
    ASSERT_EQ(d.size(), 1u) << dump(d);
    EXPECT_EQ(d[0].key, "disk_file.0.path");
    EXPECT_EQ(d[0].file, scene.string());
    EXPECT_EQ(d[0].line, 10);
    EXPECT_NE(d[0].message.find((dir.path() / "nope.txt").string()), std::string::npos)
        << d[0].message;
  }
}

TEST(SceneReader, DiskFileThatIsAFolderIsRefused) {
  // An ifstream opens a folder and reads nothing: its disks were silently dropped (issue 20).
  TempDir dir;
  fs::create_directories(dir.path() / "disks.txt");
  const fs::path scene = dir.write("s.toml", kSmall + "[[disk_file]]\npath = \"disks.txt\"\n");
  try {
    read_scene(scene.string());
    FAIL() << "accepted a folder as a disk file";
  } catch (const InputError& e) {
    const auto& d = e.diagnostics();
    ASSERT_EQ(d.size(), 1u) << dump(d);
    EXPECT_EQ(d[0].key, "disk_file.0.path");
    EXPECT_NE(d[0].message.find("is a folder, not a disk file"), std::string::npos) << d[0].message;
  }
}

TEST(SceneReader, DiskFileRelativeToSceneFolder) {
  TempDir dir;
  dir.write("data/disks.txt", "# x y r\n0 0 0.5\n\n2 0 0.5 grain  # comment\n+4 0 1e-1\n");
  const fs::path scene = dir.write(
      "s.toml",
      kSmall + "[[disk_file]]\npath = \"data/disks.txt\"\n[[loads]]\nfirst = 0\nlast = 2\n");
  const auto s = read_scene(scene.string());
  ASSERT_EQ(s.disk_files.size(), 1u);
  EXPECT_EQ(fs::path(s.disk_files[0].path), (dir.path() / "data/disks.txt").lexically_normal());
  EXPECT_EQ(s.disk_files[0].material, "grain");
  // Three disks in the file: disk 3 does not exist.
  const auto d = [&] {
    try {
      read_scene(scene.string(), {"loads.0.last=3"});
    } catch (const InputError& e) {
      return e.diagnostics();
    }
    return std::vector<Diagnostic>{};
  }();
  EXPECT_TRUE(find(d, "loads.0.last", "[0, 3)")) << dump(d);
}

TEST(SceneReader, BadDiskFileLineNamesDataFileAndLine) {
  TempDir dir;
  const fs::path data =
      dir.write("d.txt", "0 0 0.5\n# fine\n3 x 0.5\n4 0 -1\n5 0 1 2 3\n6 0 1 sand\n");
  const fs::path scene = dir.write("s.toml", kSmall + "[[disk_file]]\npath = \"d.txt\"\n");
  try {
    read_scene(scene.string());
    FAIL() << "accepted a bad disk file";
  } catch (const InputError& e) {
    const auto& d = e.diagnostics();
    ASSERT_EQ(d.size(), 4u) << dump(d);
    for (const auto& x : d) EXPECT_EQ(fs::path(x.file), data.lexically_normal());
    EXPECT_EQ(d[0].line, 3);
    EXPECT_NE(d[0].message.find("'x' is not a number"), std::string::npos);
    EXPECT_EQ(d[1].line, 4);
    EXPECT_NE(d[1].message.find("radius must be > 0"), std::string::npos);
    EXPECT_EQ(d[2].line, 5);
    EXPECT_EQ(d[3].line, 6);
    EXPECT_NE(d[3].message.find("unknown material 'sand'"), std::string::npos);
    EXPECT_EQ(d[0].key, "disk_file.0");
  }
}

// ---- geometry -------------------------------------------------------------------------------

TEST(SceneReader, OverlappingExplicitDisks) {
  const std::string text = kSmall +
                           "[[disks]]\nx = 0\ny = 0\nradius = 1\n[[disks]]\nx = 1.5\ny = 0\n"
                           "radius = 1\n[[disks]]\nx = 5\ny = 0\nradius = 1\n";
  const auto d = errors_of(text);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].key, "disks.1");
  EXPECT_EQ(d[0].line, line_of(text, "x = 1.5") - 1);
  EXPECT_NE(d[0].message.find("overlaps the disk at (0.0, 0.0)"), std::string::npos) << dump(d);
  // Touching disks (distance = r1 + r2) are fine.
  EXPECT_NO_THROW(read_scene_string(replace(text, "x = 1.5", "x = 2.0"), "t.toml"));
}

TEST(SceneReader, ManyOverlapsAreCappedAndLargeFilesAreFast) {
  TempDir dir;
  std::string lines;
  for (int i = 0; i < 50; ++i) lines += std::to_string(i) + " 0 0.75\n";  // 49 overlapping pairs
  dir.write("bad.txt", lines);
  std::string grid;  // 40000 touching disks on a square lattice, no overlap
  for (int i = 0; i < 200; ++i) {
    for (int j = 0; j < 200; ++j) grid += std::to_string(i) + " " + std::to_string(j) + " 0.5\n";
  }
  dir.write("grid.txt", grid);
  const fs::path ok = dir.write("ok.toml", kSmall + "[[disk_file]]\npath = \"grid.txt\"\n");
  EXPECT_EQ(read_scene(ok.string()).disk_files.size(), 1u);
  const fs::path bad = dir.write("bad.toml", kSmall + "[[disk_file]]\npath = \"bad.txt\"\n");
  try {
    read_scene(bad.string());
    FAIL();
  } catch (const InputError& e) {
    const auto& d = e.diagnostics();
    ASSERT_EQ(d.size(), 21u) << dump(d);
    EXPECT_EQ(d.back().message, "... and 29 more overlapping pairs of disks");
    EXPECT_NE(d[0].message.find("overlaps"), std::string::npos);
    EXPECT_GT(d[0].line, 1);
  }
}

TEST(SceneReader, PeriodicRange) {
  std::string text = kSmall +
                     "[periodic]\nx_min = 0\nx_max = 10.0\n"
                     "[[disks]]\nx = 10\ny = 0\nradius = 0.5\n"
                     "[[disks]]\nx = 5\ny = 0\nradius = 0.5\n";
  const auto d = errors_of(text);
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].key, "disks.0");
  EXPECT_NE(d[0].message.find("outside the periodic range [0.0, 10.0)"), std::string::npos);
  // x = 9.7 and x = 0.2 overlap through the period.
  text = replace(replace(text, "x = 10\n", "x = 9.7\n"), "x = 5\n", "x = 0.2\n");
  const auto e = errors_of(text);
  ASSERT_EQ(e.size(), 1u) << dump(e);
  EXPECT_NE(e[0].message.find("overlaps"), std::string::npos);
  const auto s = read_scene_string(text, "p.toml", {"disks.1.x=0.8"});
  EXPECT_TRUE(s.periodic.enabled);
  EXPECT_DOUBLE_EQ(s.periodic.x_max, 10.0);
}

TEST(SceneReader, DisksAgainstWalls) {
  const std::string text =
      kSmall +
      "[[walls]]\nname = \"ground\"\nshape = \"line\"\npoints = [[0, 0]]\nnormal = [0, 1]\n"
      "[[walls]]\nname = \"box_a\"\npoints = [[-5, -1], [5, -1]]\n"
      "[[walls]]\nname = \"box_b\"\npoints = [[-5, 9], [5, 9]]\n"
      "[[walls]]\nname = \"post\"\npoints = [[3, 0], [3, 9]]\n"
      "[[disks]]\nx = 0\ny = 0.5\nradius = 0.5\n"    // touches the ground: fine
      "[[disks]]\nx = -2\ny = -0.2\nradius = 0.1\n"  // wrong side of the ground
      "[[disks]]\nx = 2\ny = 0.3\nradius = 0.5\n"    // overlaps the ground
      "[[disks]]\nx = 3.2\ny = 4\nradius = 0.5\n"    // crosses the post
      "[[disks]]\nx = 7\ny = 4\nradius = 0.5\n";     // outside the walls' box
  const auto d = errors_of(text);
  EXPECT_EQ(d.size(), 4u) << dump(d);
  EXPECT_TRUE(find(d, "disks.1", "wrong side of line wall 'ground'")) << dump(d);
  EXPECT_TRUE(find(d, "disks.2", "overlaps line wall 'ground'")) << dump(d);
  EXPECT_TRUE(find(d, "disks.3", "crosses wall 'post'")) << dump(d);
  EXPECT_TRUE(find(d, "disks.4", "outside the bounding box of the walls")) << dump(d);
}

TEST(SceneReader, GeneratorBoxOutsideWalls) {
  const auto d = errors_of(kFull, {"generate.0.box=[0.1, 1.5, 0.7, 0.95]"});
  EXPECT_TRUE(find(d, "generate.0.box", "leaves the bounding box of the walls")) << dump(d);
}

// ---- overrides ------------------------------------------------------------------------------

TEST(SceneReader, OverridesSetValues) {
  const auto s =
      read_scene_string(kFull, "f.toml",
                        {"solver.dt=5e-5", "walls.1.mass=2.5", "laws.0.friction = 0.6",
                         "output.file=run.h5", "walls.1.drive_y.value=2e6", "periodic.x_min=-1",
                         "periodic.x_max=2", "title=\"other\"", "walls.2.points.1=[0.0, 0.4]"});
  EXPECT_DOUBLE_EQ(s.solver.dt, 5e-5);
  EXPECT_DOUBLE_EQ(s.walls[1].mass, 2.5);
  EXPECT_DOUBLE_EQ(s.pair_laws[0].friction, 0.6);
  EXPECT_EQ(s.output.file, "run.h5");  // a bare word is taken as a string
  EXPECT_DOUBLE_EQ(s.walls[1].drive_y.value, 2e6);
  EXPECT_TRUE(s.periodic.enabled);
  EXPECT_DOUBLE_EQ(s.periodic.x_min, -1.0);
  EXPECT_EQ(s.title, "other");
  EXPECT_DOUBLE_EQ(s.walls[2].points[1].y(), 0.4);
  EXPECT_NE(s.resolved_text.find("dt = 5e-05"), std::string::npos) << s.resolved_text;
}

TEST(SceneReader, OverrideOfUnknownKey) {
  const auto d = errors_of(kFull, {"solver.dtt=1e-4", "solvr.dt=1", "walls.7.mass=1",
                                   "walls.x.mass=1", "solver.dt.x=1", "nonsense"});
  EXPECT_EQ(d.size(), 6u) << dump(d);
  for (const auto& x : d) EXPECT_EQ(x.file, "--set");
  EXPECT_TRUE(find(d, "solver.dtt", "unknown key 'dtt' (did you mean 'dt'?)")) << dump(d);
  EXPECT_TRUE(find(d, "solvr", "did you mean 'solver'?")) << dump(d);
  EXPECT_TRUE(find(d, "walls.7", "out of range ('walls' has 3 entries)")) << dump(d);
  EXPECT_TRUE(find(d, "walls.x", "address its entries by index")) << dump(d);
  EXPECT_TRUE(find(d, "solver.dt.x", "not a table or an array")) << dump(d);
  EXPECT_TRUE(find(d, "nonsense", "expected key=value")) << dump(d);
}

TEST(SceneReader, OverrideWithBadValue) {
  const auto d = errors_of(kFull, {"solver.dt=[1, 2"});
  ASSERT_EQ(d.size(), 1u) << dump(d);
  EXPECT_EQ(d[0].key, "solver.dt");
  EXPECT_NE(d[0].message.find("cannot parse value"), std::string::npos);
  const auto e = errors_of(kFull, {"solver.dt=abc"});  // taken as a string: wrong type
  EXPECT_TRUE(find(e, "solver.dt", "expected a number, got a string")) << dump(e);
}

// ---- several errors at once -----------------------------------------------------------------

TEST(SceneReader, ReportsAllErrorsWithTheirLines) {
  std::string text = replace(kFull, "density = 7800.0", "density = -1");
  text = replace(text, "rolling_friction = 0.1", "rolling_frition = 0.1");
  text = replace(text, "criterion = \"quad\"", "criterion = \"quadratic\"");
  text = replace(text, "frame_every = 50", "frame_every = \"often\"");
  try {
    read_scene_string(text, "multi.toml");
    FAIL();
  } catch (const InputError& e) {
    const auto& d = e.diagnostics();
    ASSERT_EQ(d.size(), 4u) << dump(d);
    const Diagnostic* a = find(d, "materials.1.density", "must be > 0");
    const Diagnostic* b = find(d, "laws.0.rolling_frition", "did you mean 'rolling_friction'?");
    const Diagnostic* c = find(d, "solver.criterion", "unknown value \"quadratic\"");
    const Diagnostic* f = find(d, "output.frame_every", "expected an integer, got a string");
    ASSERT_TRUE(a && b && c && f) << dump(d);
    EXPECT_EQ(a->line, line_of(text, "density = -1"));
    EXPECT_EQ(b->line, line_of(text, "rolling_frition"));
    EXPECT_EQ(c->line, line_of(text, "\"quadratic\""));
    EXPECT_EQ(f->line, line_of(text, "\"often\""));
    for (const auto& x : d) EXPECT_EQ(x.file, "multi.toml");
    // what() lists them all, one per line, as "file:line: key: message".
    const std::string what = e.what();
    EXPECT_NE(
        what.find("multi.toml:" + std::to_string(a->line) + ": materials.1.density: must be > 0"),
        std::string::npos)
        << what;
    EXPECT_EQ(std::count(what.begin(), what.end(), '\n'), 3);
  }
}

// ---- resolved text --------------------------------------------------------------------------

TEST(SceneReader, ResolvedTextReparsesToTheSameScene) {
  const auto a = read_scene_string(kFull, "full.toml", {"laws.0.friction=0.1", "solver.theta=0.7"});
  EXPECT_NE(a.resolved_text.find("[solver]"), std::string::npos);
  EXPECT_NE(a.resolved_text.find("bond_eps_n = 0.02"), std::string::npos);  // defaults written
  const auto b = read_scene_string(a.resolved_text, "resolved.toml");
  EXPECT_EQ(b.resolved_text, a.resolved_text);
  EXPECT_EQ(b.title, a.title);
  EXPECT_EQ(b.gravity, a.gravity);
  ASSERT_EQ(b.pair_laws.size(), a.pair_laws.size());
  EXPECT_EQ(b.pair_laws[0].friction, 0.1);
  EXPECT_EQ(b.pair_laws[0].bond_strength, a.pair_laws[0].bond_strength);
  EXPECT_EQ(b.materials[1].density, a.materials[1].density);
  ASSERT_EQ(b.disks.size(), a.disks.size());
  EXPECT_EQ(b.disks[0].position, a.disks[0].position);
  EXPECT_EQ(b.disks[0].velocity, a.disks[0].velocity);
  EXPECT_EQ(b.disk_generators[0].x_max, a.disk_generators[0].x_max);
  EXPECT_EQ(b.disk_generators[0].seed, a.disk_generators[0].seed);
  ASSERT_EQ(b.walls.size(), a.walls.size());
  for (std::size_t k = 0; k < a.walls.size(); ++k) {
    EXPECT_EQ(b.walls[k].name, a.walls[k].name);
    EXPECT_EQ(b.walls[k].points, a.walls[k].points);
    EXPECT_EQ(b.walls[k].drive_y.kind, a.walls[k].drive_y.kind);
    EXPECT_EQ(b.walls[k].drive_y.value, a.walls[k].drive_y.value);
    EXPECT_EQ(b.walls[k].mass, a.walls[k].mass);
  }
  EXPECT_EQ(b.solver.theta, 0.7);
  EXPECT_EQ(b.solver.dt, a.solver.dt);
  EXPECT_EQ(b.solver.criterion, a.solver.criterion);
  EXPECT_EQ(b.bonds.enabled, a.bonds.enabled);
  EXPECT_EQ(b.output.frame_every, a.output.frame_every);
}

TEST(SceneReader, ResolvedTextOfAPeriodicSceneKeepsThePeriod) {
  const auto a = read_scene_string(kSmall + "[periodic]\nx_min = 0.1\nx_max = 0.3\n", "p.toml");
  const auto b = read_scene_string(a.resolved_text, "r.toml");
  EXPECT_TRUE(b.periodic.enabled);
  EXPECT_EQ(b.periodic.x_min, 0.1);
  EXPECT_EQ(b.periodic.x_max, 0.3);
}

// ---- the shipped scenes ---------------------------------------------------------------------

TEST(SceneReader, ShippedScenesAreValid) {
  const fs::path input = fs::path(TALUS_SOURCE_DIR) / "input";
  std::vector<fs::path> scenes = {input / "small.toml"};
  if (fs::exists(input / "examples")) {
    for (const auto& e : fs::directory_iterator(input / "examples")) {
      if (e.path().extension() == ".toml") scenes.push_back(e.path());
    }
  }
  EXPECT_GE(scenes.size(), 3u);
  for (const auto& p : scenes) {
    SCOPED_TRACE(p.string());
    try {
      const auto s = read_scene(p.string());
      EXPECT_FALSE(s.title.empty());
      std::ifstream in(p);
      std::string first;
      std::getline(in, first);
      EXPECT_EQ(first.rfind("# talus run input/", 0), 0u) << first;
    } catch (const InputError& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

}  // namespace

namespace {

TEST(SceneReader, ExampleOfTheInputReferenceIsValid) {
  std::ifstream in(fs::path(TALUS_SOURCE_DIR) / "docs" / "input.md");
  ASSERT_TRUE(in);
  std::string line, example;
  bool in_section = false, in_block = false;
  while (std::getline(in, line)) {
    if (line.rfind("## A complete small example", 0) == 0) in_section = true;
    if (!in_section) continue;
    if (!in_block && line == "```toml") {
      in_block = true;
    } else if (in_block && line == "```") {
      break;
    } else if (in_block) {
      example += line + "\n";
    }
  }
  ASSERT_FALSE(example.empty());
  try {
    const auto s = talus::io::read_scene_string(example, "input.md");
    EXPECT_EQ(s.walls.size(), 3u);
    EXPECT_TRUE(s.bonds.enabled);
  } catch (const talus::InputError& e) {
    ADD_FAILURE() << e.what();
  }
}

}  // namespace

// ---- [sample] and [biaxial] -----------------------------------------------------------------

namespace {

const std::string kBiaxial = R"([[materials]]
name = "grain"
[[materials]]
name = "wall"
[[laws]]
a = "grain"
b = "grain"
friction = 0.3
[[laws]]
a = "grain"
b = "wall"
[sample]
file = "prepared/s.h5"
material = "grain"
wall_material = "wall"
count = 100
d_min = 1.0
d_max = 4.0
width = 20.0
[biaxial]
pressure = 1e6
)";

TEST(SceneReader, BiaxialSceneNeedsNoStepCountAndResolvesDefaults) {
  const auto s = read_scene_string(kBiaxial, "b.toml");
  EXPECT_TRUE(talus::protocols::sample_spec(s).enabled);
  EXPECT_TRUE(talus::protocols::biaxial_spec(s).enabled);
  EXPECT_EQ(s.solver.steps, 0);
  EXPECT_EQ(talus::protocols::biaxial_spec(s).v_max, 0.25);
  EXPECT_EQ(talus::protocols::biaxial_spec(s).residual_from, 0.7);
  EXPECT_TRUE(talus::protocols::biaxial_spec(s).residual_relative);
  EXPECT_EQ(talus::protocols::sample_spec(s).relax_damping, 0.02);
  // The resolved text reads back to the same scene and the same preparation.
  const auto t = read_scene_string(s.resolved_text, "r.toml");
  EXPECT_EQ(t.resolved_text, s.resolved_text);
  EXPECT_EQ(talus::protocols::sample_section_toml(talus::protocols::sample_spec(t)),
            talus::protocols::sample_section_toml(talus::protocols::sample_spec(s)));
  EXPECT_EQ(talus::protocols::sample_spec(t).file, "prepared/s.h5");
  // The default peak settings are not written (the text of the versions before them); others
  // are, and read back.
  EXPECT_EQ(s.resolved_text.find("peak_"), std::string::npos) << s.resolved_text;
  const auto p = read_scene_string(
      kBiaxial, "b.toml",
      {"biaxial.peak_window=[0.001, 0.05]", "biaxial.peak_drop=3", "biaxial.peak_smoothing=0.004"});
  const auto q = read_scene_string(p.resolved_text, "r.toml");
  EXPECT_EQ(q.resolved_text, p.resolved_text);
  EXPECT_EQ(talus::protocols::biaxial_spec(q).peak_from, 0.001);
  EXPECT_EQ(talus::protocols::biaxial_spec(q).peak_to, 0.05);
  EXPECT_EQ(talus::protocols::biaxial_spec(q).peak_drop, 3.0);
  EXPECT_EQ(talus::protocols::biaxial_spec(q).peak_smoothing, 0.004);
}

TEST(SceneReader, BiaxialSectionErrors) {
  // Walls and other disk sources do not belong with a prepared sample.
  auto d = errors_of(kBiaxial + "[[walls]]\npoints = [[0, 0], [1, 0]]\nmaterial = \"wall\"\n");
  EXPECT_TRUE(find(d, "walls", "not allowed with [sample]")) << dump(d);
  d = errors_of("gravity = [0, -9.81]\n" + kBiaxial);
  EXPECT_TRUE(find(d, "gravity", "without gravity")) << dump(d);
  d = errors_of(replace(kBiaxial, "wall_material = \"wall\"", "wall_material = \"wal\""));
  EXPECT_TRUE(find(d, "sample.wall_material", "did you mean 'wall'")) << dump(d);
  d = errors_of(replace(kBiaxial, "width = 20.0", "width = 5.0"));
  EXPECT_TRUE(find(d, "sample.width", "two of the largest disks")) << dump(d);
  d = errors_of(kBiaxial + "residual_window = [0.7, 1.5]\n");
  EXPECT_TRUE(find(d, "biaxial.residual_window", "fractions")) << dump(d);
  d = errors_of(kBiaxial + "axial_strain = 1.5\n");
  EXPECT_TRUE(find(d, "biaxial.axial_strain", "")) << dump(d);
  d = errors_of(kBiaxial + "pressur = 2e6\n");
  EXPECT_TRUE(find(d, "biaxial.pressur", "did you mean 'pressure'")) << dump(d);
  // [biaxial] alone has no sample to run on.
  const std::string no_sample = kBiaxial.substr(0, kBiaxial.find("[sample]")) + "[biaxial]\n" +
                                "pressure = 1e6\n[solver]\nsteps = 10\n";
  d = errors_of(no_sample);
  EXPECT_TRUE(find(d, "biaxial", "needs a [sample] section")) << dump(d);
  // The grain-wall law is required, and the grain-grain one.
  d = errors_of(replace(kBiaxial, "[[laws]]\na = \"grain\"\nb = \"wall\"\n", ""));
  EXPECT_TRUE(find(d, "laws", "'grain' and 'wall'")) << dump(d);
  d = errors_of(replace(kBiaxial, "[[laws]]\na = \"grain\"\nb = \"grain\"\nfriction = 0.3\n", ""));
  EXPECT_TRUE(find(d, "laws", "'grain' and 'grain'")) << dump(d);
  // [sample]'s own keys, read by its section reader with the scene reader's rules.
  d = errors_of(replace(kBiaxial, "material = \"grain\"", "material = \"grian\""));
  EXPECT_TRUE(find(d, "sample.material", "did you mean 'grain'")) << dump(d);
  d = errors_of(replace(kBiaxial, "d_min = 1.0", "d_min = 1e-320"));
  EXPECT_TRUE(find(d, "sample.d_min", "must be >= 1e-100")) << dump(d);
  d = errors_of(replace(kBiaxial, "count = 100", "count = 0"));
  EXPECT_TRUE(find(d, "sample.count", "")) << dump(d);
  d = errors_of(replace(kBiaxial, "d_max = 4.0", "d_max = 0.5"));
  EXPECT_TRUE(find(d, "sample.d_max", "must be >= d_min = 1")) << dump(d);
  d = errors_of(kBiaxial + "[sample.relaxation]\ndamping = 1.0\n");
  EXPECT_TRUE(find(d, "sample.relaxation.damping", "")) << dump(d);
}

TEST(SceneReader, ShippedBiaxialScenesAreValid) {
  const fs::path input = fs::path(TALUS_SOURCE_DIR) / "input";
  for (const char* name : {"biaxial.toml", "biaxial_small.toml"}) {
    SCOPED_TRACE(name);
    try {
      const auto s = read_scene((input / name).string());
      EXPECT_TRUE(talus::protocols::biaxial_spec(s).enabled &&
                  talus::protocols::sample_spec(s).enabled);
      std::ifstream in(input / name);
      std::string first;
      std::getline(in, first);
      EXPECT_EQ(first.rfind("# talus prepare input/", 0), 0u) << first;
    } catch (const InputError& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

}  // namespace
