// H5mdWriter: the H5MD layout, the values read back with the HDF5 C API, the temporary-file
// protocol, the XDMF companion and the Python tools. Rank-aware: also runs under mpiexec
// (disk g is owned by rank g % size; rank 0 checks the file).
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/io/h5md_writer.hpp"

namespace fs = std::filesystem;
using talus::Real;
using talus::Vec2;

namespace {

/// Initialises MPI once for the test program unless someone else already did.
class MpiEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
      MPI_Init(nullptr, nullptr);
      owns_ = true;
    }
  }
  void TearDown() override {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (owns_ && !finalized) MPI_Finalize();
  }

 private:
  bool owns_ = false;
};

[[maybe_unused]] ::testing::Environment* const kMpiEnvironment =
    ::testing::AddGlobalTestEnvironment(new MpiEnvironment);

constexpr int kDisks = 7;
constexpr Real kDt = 1e-3;

int mpi_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int mpi_size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

/// A fresh directory, the same on every rank.
fs::path scratch_dir(const std::string& name) {
  long long pid = static_cast<long long>(getpid());
  MPI_Bcast(&pid, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
  const fs::path dir =
      fs::temp_directory_path() / ("talus_h5md_" + std::to_string(pid) + "_" + name);
  if (mpi_rank() == 0) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return dir;
}

Vec2 position_of(int g, int frame) {
  return Vec2(g + 0.25 * frame, 2.0 * g + 0.5);
}
Vec2 velocity_of(int g, int frame) {
  return Vec2(g + frame, -g);
}

/// This rank's disks, added in decreasing global-id order (out of order on purpose).
talus::bodies::DiskStore make_disks(int frame) {
  talus::bodies::DiskStore d;
  for (int g = kDisks - 1; g >= 0; --g)
    if (g % mpi_size() == mpi_rank())
      d.add(g, position_of(g, frame), 0.1 + 0.01 * g, 2600.0, g % 2, 0.1 * g + frame,
            velocity_of(g, frame), -1.0 * g);
  return d;
}

std::vector<talus::bodies::Wall> make_walls() {
  using talus::bodies::AxisDrive;
  using talus::bodies::Wall;
  std::vector<Wall> w;
  w.emplace_back("bottom", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(0, 1), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  w.emplace_back("top", Wall::Shape::segment, std::vector<Vec2>{Vec2(0, 20), Vec2(7, 20)},
                 Vec2(0, -1), 1, AxisDrive{}, AxisDrive{}, 0.0);
  return w;
}

/// One contact with a wall per owned disk, plus on rank 0 a disk-disk contact (the first
/// two owned disks), i = the disk with the larger global id.
talus::contacts::ContactList make_contacts(const talus::bodies::DiskStore& d) {
  talus::contacts::ContactList c;
  for (talus::Index k = 0; k < d.n_local(); ++k) {
    const auto g = d.global_id()[k];
    talus::contacts::ContactSolve s;
    s.i = k;
    s.j = d.size() + static_cast<talus::Index>(g % 2);
    s.n = Vec2(0, 1);
    s.rn = 1.0 + g;
    s.rt = 0.5 * g;
    s.rs = 0.01 * g;
    talus::contacts::ContactInfo info;
    info.key = {g, talus::contacts::wall_key(static_cast<int>(g % 2), 0)};
    info.wall = static_cast<talus::Index>(g % 2);
    info.gap = -1e-4 * g;
    info.point = Vec2(g, 0.1 * g);
    info.bond = g % 2 == 0 ? talus::contacts::BondState::intact
                           : talus::contacts::BondState::broken_sliding;
    c.solve().push_back(s);
    c.info().push_back(info);
  }
  if (mpi_rank() == 0 && d.n_local() >= 2) {
    talus::contacts::ContactSolve s;
    s.i = 0;  // largest owned gid (added first)
    s.j = 1;
    s.n = Vec2(0.6, 0.8);
    s.rn = 3.0;
    s.rt = -1.0;
    s.rs = 0.5;
    talus::contacts::ContactInfo info;
    info.key = {d.global_id()[0], d.global_id()[1]};  // key.a is the gid of body i
    info.gap = 2e-5;
    info.point = Vec2(1.5, 2.5);
    c.solve().push_back(s);
    c.info().push_back(info);
  }
  return c;
}

talus::solver::StepReport make_report(int row) {
  talus::solver::StepReport r;
  r.step = 10 * (row + 1);
  r.time = r.step * kDt;
  r.n_contacts = 100 + row;
  r.n_active = 50 + row;
  r.solve.sweeps = 20 + row;
  r.solve.converged = row % 2 == 0;
  r.solve.crit_sum_n = 1e-5 / (row + 1);
  r.solve.crit_quad = 1e-6 / (row + 1);
  r.solve.residual = 1e-7 / (row + 1);
  r.solve.not_converged_steps = row / 2;
  r.kinetic_energy = 0.5 * row;
  r.bonds_intact = 30 - row;
  r.bonds_broken_tension = row;
  r.bonds_broken_sliding = 2 * row;
  r.bonds_broken_rolling = 3 * row;
  r.max_penetration = 1e-5 * row;
  return r;
}

talus::io::OutputInfo make_info(const fs::path& path) {
  talus::io::OutputInfo info;
  info.path = path.string();
  info.scene_text = "[solver]\ndt = 1e-3\n# a \"quoted\" line\n";
  info.scene_file = "scenes/test.toml";
  info.command_line = "talus run scenes/test.toml";
  info.kernel = "frictional";
  info.wall_names = {"bottom", "top"};
  info.material_names = {"sand", "cement"};
  info.dt = kDt;
  info.periodic_x = true;
  info.x_min = -1.0;
  info.x_max = 8.0;
  return info;
}

/// Writes the standard small run: static data, two frames, a contact snapshot, n_rows rows.
void write_run(const fs::path& path, int n_rows = 3) {
  talus::io::H5mdWriter w(make_info(path), MPI_COMM_WORLD);
  auto walls = make_walls();
  const auto d0 = make_disks(0);
  w.write_static(d0);
  w.write_frame(0, 0.0, d0);
  const auto d1 = make_disks(1);
  w.write_frame(10, 10 * kDt, d1);
  w.write_contacts(10, 10 * kDt, make_contacts(d1), d1);
  for (int row = 0; row < n_rows; ++row) {
    walls[1].displacement() = Vec2(0, -0.01 * row);
    walls[1].reaction() = Vec2(0.5 * row, -2.0 * row);
    w.append_observables(make_report(row), walls);
  }
  w.close();
}

// ---- reading back with the HDF5 C API -----------------------------------------------------

struct Data {
  std::vector<hsize_t> dims;
  std::vector<double> d;
  std::vector<long long> i;
};

Data read(hid_t file, const std::string& path, bool integer = false) {
  Data out;
  const hid_t ds = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  EXPECT_GE(ds, 0) << path;
  if (ds < 0) return out;
  const hid_t sp = H5Dget_space(ds);
  const int nd = H5Sget_simple_extent_ndims(sp);
  out.dims.resize(static_cast<std::size_t>(nd));
  H5Sget_simple_extent_dims(sp, out.dims.data(), nullptr);
  const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp));
  if (integer) {
    out.i.resize(n);
    if (n > 0) H5Dread(ds, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.i.data());
  } else {
    out.d.resize(n);
    if (n > 0) H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.d.data());
  }
  H5Sclose(sp);
  H5Dclose(ds);
  return out;
}

std::string read_string_dataset(hid_t file, const std::string& path) {
  const hid_t ds = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  if (ds < 0) return "<missing>";
  const hid_t t = H5Dget_type(ds);
  std::string s(H5Tget_size(t), '\0');
  H5Dread(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, s.data());
  H5Tclose(t);
  H5Dclose(ds);
  return s.substr(0, s.find('\0'));
}

std::string read_string_attribute(hid_t file, const std::string& obj, const std::string& name) {
  const hid_t a = H5Aopen_by_name(file, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return "<missing>";
  const hid_t t = H5Aget_type(a);
  std::string s(H5Tget_size(t), '\0');
  H5Aread(a, t, s.data());
  H5Tclose(t);
  H5Aclose(a);
  return s.substr(0, s.find('\0'));
}

std::vector<long long> read_int_attribute(hid_t file, const std::string& obj,
                                          const std::string& name) {
  const hid_t a = H5Aopen_by_name(file, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return {};
  const hid_t sp = H5Aget_space(a);
  std::vector<long long> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp)));
  H5Aread(a, H5T_NATIVE_LLONG, v.data());
  H5Sclose(sp);
  H5Aclose(a);
  return v;
}

int run_command(const std::string& cmd) {
  const int status = std::system(cmd.c_str());
  if (status == -1 || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// ---- tests ------------------------------------------------------------------------------

TEST(H5mdWriter, WritesTheH5mdLayoutAndValues) {
  const fs::path dir = scratch_dir("layout");
  const fs::path path = dir / "run.h5";
  write_run(path);
  if (mpi_rank() == 0)
    [&] {
      EXPECT_TRUE(fs::exists(path));
      EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
      EXPECT_TRUE(fs::exists(dir / "run.xdmf"));

      const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      ASSERT_GE(f, 0);
      EXPECT_EQ(read_int_attribute(f, "/h5md", "version"), (std::vector<long long>{1, 1}));
      // The author is the person who ran it (the creator is the program): never empty, and
      // TALUS_AUTHOR when set (Cli.OutputNamesThePersonWhoRanItAsItsAuthor checks that).
      const std::string author = read_string_attribute(f, "/h5md/author", "name");
      EXPECT_FALSE(author.empty());
      if (const char* e = std::getenv("TALUS_AUTHOR"); e && *e) {
        EXPECT_EQ(author, e);
      }
      EXPECT_EQ(read_string_attribute(f, "/h5md/creator", "name"), "talus");
      EXPECT_EQ(read_int_attribute(f, "/particles/disks/box", "dimension"),
                (std::vector<long long>{2}));
      const Data edges = read(f, "/particles/disks/box/edges");
      ASSERT_EQ(edges.d.size(), 2u);
      EXPECT_DOUBLE_EQ(edges.d[0], 9.0);

      const Data pos = read(f, "/particles/disks/position/value");
      ASSERT_EQ(pos.dims, (std::vector<hsize_t>{2, kDisks, 2}));
      const Data vel = read(f, "/particles/disks/velocity/value");
      ASSERT_EQ(vel.dims, (std::vector<hsize_t>{2, kDisks, 2}));
      const Data ang = read(f, "/particles/disks/angle/value");
      ASSERT_EQ(ang.dims, (std::vector<hsize_t>{2, kDisks}));
      const Data om = read(f, "/particles/disks/omega/value");
      for (int fr = 0; fr < 2; ++fr)
        for (int g = 0; g < kDisks; ++g) {
          const std::size_t r = static_cast<std::size_t>(fr * kDisks + g);
          EXPECT_DOUBLE_EQ(pos.d[2 * r], position_of(g, fr).x()) << fr << " " << g;
          EXPECT_DOUBLE_EQ(pos.d[2 * r + 1], position_of(g, fr).y());
          EXPECT_DOUBLE_EQ(vel.d[2 * r], velocity_of(g, fr).x());
          EXPECT_DOUBLE_EQ(vel.d[2 * r + 1], velocity_of(g, fr).y());
          EXPECT_DOUBLE_EQ(ang.d[r], 0.1 * g + fr);
          EXPECT_DOUBLE_EQ(om.d[r], -1.0 * g);
        }
      for (const char* s : {"position", "velocity", "angle", "omega"}) {
        const Data step = read(f, std::string("/particles/disks/") + s + "/step", true);
        EXPECT_EQ(step.i, (std::vector<long long>{0, 10})) << s;
        const Data time = read(f, std::string("/particles/disks/") + s + "/time");
        ASSERT_EQ(time.d.size(), 2u);
        EXPECT_DOUBLE_EQ(time.d[1], 10 * kDt);
      }
      const Data radius = read(f, "/particles/disks/radius");
      const Data material = read(f, "/particles/disks/material", true);
      const Data id = read(f, "/particles/disks/id", true);
      ASSERT_EQ(radius.dims, (std::vector<hsize_t>{kDisks}));
      for (int g = 0; g < kDisks; ++g) {
        EXPECT_DOUBLE_EQ(radius.d[g], 0.1 + 0.01 * g);
        EXPECT_EQ(material.i[g], g % 2);
        EXPECT_EQ(id.i[g], g);
      }

      // contacts: one per disk with a wall, plus the disk-disk contact of rank 0
      const std::string c = "/contacts/frames/000000/";
      EXPECT_EQ(read_int_attribute(f, "/contacts/frames/000000", "step"),
                (std::vector<long long>{10}));
      const Data bi = read(f, c + "body_i", true), bj = read(f, c + "body_j", true);
      const Data point = read(f, c + "point"), normal = read(f, c + "normal");
      const Data impulse = read(f, c + "impulse"), force = read(f, c + "force");
      const Data moment = read(f, c + "moment"), gap = read(f, c + "gap");
      const Data bond = read(f, c + "bond", true);
      // the disk-disk contact exists when rank 0 owns two disks
      const bool pair = (kDisks + mpi_size() - 1) / mpi_size() >= 2;
      const std::size_t nc = kDisks + (pair ? 1 : 0);
      ASSERT_EQ(bi.dims, (std::vector<hsize_t>{nc}));
      ASSERT_EQ(point.dims, (std::vector<hsize_t>{nc, 2}));
      ASSERT_EQ(impulse.dims, (std::vector<hsize_t>{nc, 3}));
      ASSERT_EQ(force.dims, (std::vector<hsize_t>{nc, 2}));
      ASSERT_EQ(bond.dims, (std::vector<hsize_t>{nc}));
      int n_wall = 0, n_pair = 0;
      for (std::size_t k = 0; k < nc; ++k) {
        const long long g = bi.i[k];
        if (bj.i[k] < 0) {
          ++n_wall;
          EXPECT_EQ(bj.i[k], -1 - g % 2);
          EXPECT_DOUBLE_EQ(point.d[2 * k], static_cast<double>(g));
          EXPECT_DOUBLE_EQ(normal.d[2 * k + 1], 1.0);
          EXPECT_DOUBLE_EQ(impulse.d[3 * k], 1.0 + g);
          EXPECT_DOUBLE_EQ(impulse.d[3 * k + 1], 0.5 * g);
          // n = (0, 1), t = perp_cw(n) = (1, 0): f = (T, N) / dt
          EXPECT_NEAR(force.d[2 * k], 0.5 * g / kDt, 1e-9);
          EXPECT_NEAR(force.d[2 * k + 1], (1.0 + g) / kDt, 1e-9);
          EXPECT_NEAR(moment.d[k], 0.01 * g / kDt, 1e-9);
          EXPECT_DOUBLE_EQ(gap.d[k], -1e-4 * g);
          EXPECT_EQ(bond.i[k], g % 2 == 0 ? 1 : 3);
        } else {
          ++n_pair;
          EXPECT_EQ(bi.i[k], kDisks - 1 - (kDisks - 1) % mpi_size());
          EXPECT_DOUBLE_EQ(point.d[2 * k + 1], 2.5);
          // n = (0.6, 0.8), t = (0.8, -0.6), N = 3, T = -1
          EXPECT_NEAR(force.d[2 * k], (3.0 * 0.6 - 0.8) / kDt, 1e-9);
          EXPECT_NEAR(force.d[2 * k + 1], (3.0 * 0.8 + 0.6) / kDt, 1e-9);
          EXPECT_NEAR(moment.d[k], 0.5 / kDt, 1e-9);
          EXPECT_EQ(bond.i[k], 0);
        }
      }
      EXPECT_EQ(n_wall, kDisks);
      EXPECT_EQ(n_pair, pair ? 1 : 0);

      // observables
      const Data nco = read(f, "/observables/n_contacts/value", true);
      EXPECT_EQ(nco.i, (std::vector<long long>{100, 101, 102}));
      EXPECT_EQ(read(f, "/observables/sweeps/step", true).i, (std::vector<long long>{10, 20, 30}));
      EXPECT_EQ(read(f, "/observables/converged/value", true).i, (std::vector<long long>{1, 0, 1}));
      EXPECT_EQ(read(f, "/observables/bonds_broken_rolling/value", true).i,
                (std::vector<long long>{0, 3, 6}));
      const Data crit = read(f, "/observables/crit_quad/value");
      ASSERT_EQ(crit.d.size(), 3u);
      EXPECT_DOUBLE_EQ(crit.d[2], 1e-6 / 3);
      const Data wf = read(f, "/observables/walls/top/force/value");
      ASSERT_EQ(wf.dims, (std::vector<hsize_t>{3, 2}));
      EXPECT_DOUBLE_EQ(wf.d[4], 1.0);
      EXPECT_DOUBLE_EQ(wf.d[5], -4.0);
      const Data wp = read(f, "/observables/walls/top/position/value");
      EXPECT_DOUBLE_EQ(wp.d[5], -0.02);
      const Data wpts = read(f, "/parameters/walls/top/points");
      ASSERT_EQ(wpts.dims, (std::vector<hsize_t>{2, 2}));
      EXPECT_DOUBLE_EQ(wpts.d[2], 7.0);
      EXPECT_EQ(read_string_attribute(f, "/parameters/walls/bottom", "shape"), "line");

      // parameters
      EXPECT_EQ(read_string_dataset(f, "/parameters/scene"), make_info(path).scene_text);
      EXPECT_EQ(read_string_attribute(f, "/parameters", "kernel"), "frictional");
      EXPECT_EQ(read_string_attribute(f, "/parameters", "command_line"),
                "talus run scenes/test.toml");
      EXPECT_NE(read_string_attribute(f, "/parameters/build", "git_hash"), "<missing>");
      H5Fclose(f);
    }();
  MPI_Barrier(MPI_COMM_WORLD);
  if (mpi_rank() == 0) fs::remove_all(dir);
}

/// A scalar attribute's string when it is a variable-length ASCII string (the units module's
/// form), else "<not a variable-length ASCII string>".
std::string read_vl_ascii_attribute(hid_t file, const std::string& obj, const std::string& name) {
  const hid_t a = H5Aopen_by_name(file, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return "<missing>";
  const hid_t t = H5Aget_type(a);
  const hid_t sp = H5Aget_space(a);
  std::string out = "<not a variable-length ASCII string>";
  if (H5Tget_class(t) == H5T_STRING && H5Tis_variable_str(t) > 0 &&
      H5Tget_cset(t) == H5T_CSET_ASCII && H5Sget_simple_extent_type(sp) == H5S_SCALAR) {
    char* text = nullptr;
    if (H5Aread(a, t, &text) >= 0 && text) {
      out = text;
      H5free_memory(text);
    }
  }
  H5Sclose(sp);
  H5Tclose(t);
  H5Aclose(a);
  return out;
}

/// The H5MD 1.1 items of issue 20: the units module declared (h5md/modules/units, version
/// [1, 0], system "SI") with variable-length ASCII `unit` attributes, the disks' `species`
/// (the material index, the same dataset as `material`), and the contacts between disks as
/// H5MD connectivity: connectivity/contacts, a time-dependent list of pairs of particle ids
/// referring to /particles/disks, one row per contact snapshot padded with -1.
TEST(H5mdWriter, WritesH5md11SpeciesConnectivityAndTheUnitsModule) {
  const fs::path dir = scratch_dir("h5md11");
  const fs::path path = dir / "run.h5";
  // Two contact snapshots, all on rank 0 (the others pass none): in the first the disk
  // pairs (6, 3), (5, 2), (5, 1) and disk 5 on wall 1 (b < 0: wall -1 - b), which is no pair of
  // particles; in the second the pair (4, 0).
  const auto pairs_of = [](std::vector<std::pair<talus::GlobalId, talus::GlobalId>> pairs) {
    talus::contacts::ContactList c;
    if (mpi_rank() != 0) return c;
    for (const auto& [a, b] : pairs) {
      talus::contacts::ContactSolve s;
      s.n = Vec2(1, 0);
      s.rn = 1.0;
      talus::contacts::ContactInfo info;
      info.key = {a, b >= 0 ? b : talus::contacts::wall_key(static_cast<int>(-1 - b), 0)};
      if (b < 0) info.wall = static_cast<talus::Index>(-1 - b);
      c.solve().push_back(s);
      c.info().push_back(info);
    }
    return c;
  };
  {
    talus::io::H5mdWriter w(make_info(path), MPI_COMM_WORLD);
    const auto d0 = make_disks(0);
    w.write_static(d0);
    w.write_frame(0, 0.0, d0);
    w.write_contacts(10, 10 * kDt, pairs_of({{6, 3}, {5, 2}, {5, -2}, {5, 1}}), d0);
    w.write_contacts(20, 20 * kDt, pairs_of({{4, 0}}), d0);
    w.append_observables(make_report(0), make_walls());
    w.close();
  }
  if (mpi_rank() == 0)
    [&] {
      const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      ASSERT_GE(f, 0);
      // the units module
      EXPECT_EQ(read_int_attribute(f, "/h5md/modules/units", "version"),
                (std::vector<long long>{1, 0}));
      EXPECT_EQ(read_vl_ascii_attribute(f, "/h5md/modules/units", "system"), "SI");
      EXPECT_EQ(read_vl_ascii_attribute(f, "/particles/disks/position/value", "unit"), "m");
      EXPECT_EQ(read_vl_ascii_attribute(f, "/particles/disks/position/time", "unit"), "s");
      EXPECT_EQ(read_vl_ascii_attribute(f, "/particles/disks/velocity/value", "unit"), "m s-1");
      EXPECT_EQ(read_vl_ascii_attribute(f, "/particles/disks/radius", "unit"), "m");
      EXPECT_EQ(read_vl_ascii_attribute(f, "/observables/kinetic_energy/value", "unit"), "J m-1");
      EXPECT_EQ(read_vl_ascii_attribute(f, "/contacts/frames/000000/force", "unit"), "N m-1");
      EXPECT_EQ(read_vl_ascii_attribute(f, "/xdmf/frames/000000/position", "unit"), "m");

      // species: the material of each disk, one dataset with two names
      const Data species = read(f, "/particles/disks/species", true);
      ASSERT_EQ(species.dims, (std::vector<hsize_t>{kDisks}));
      for (int g = 0; g < kDisks; ++g) EXPECT_EQ(species.i[g], g % 2) << g;
      {
        H5O_info_t a, b;
        ASSERT_GE(H5Oget_info_by_name(f, "/particles/disks/species", &a, H5P_DEFAULT), 0);
        ASSERT_GE(H5Oget_info_by_name(f, "/particles/disks/material", &b, H5P_DEFAULT), 0);
        EXPECT_EQ(a.addr, b.addr);
      }

      // connectivity: the disk-disk pairs of each snapshot, padded with -1
      EXPECT_EQ(read(f, "/connectivity/contacts/step", true).i, (std::vector<long long>{10, 20}));
      const Data time = read(f, "/connectivity/contacts/time");
      ASSERT_EQ(time.d.size(), 2u);
      EXPECT_DOUBLE_EQ(time.d[1], 20 * kDt);
      const Data pairs = read(f, "/connectivity/contacts/value", true);
      ASSERT_EQ(pairs.dims, (std::vector<hsize_t>{2, 3, 2}));
      EXPECT_EQ(pairs.i, (std::vector<long long>{5, 1, 5, 2, 6, 3, 4, 0, -1, -1, -1, -1}));
      // the wall contact stays in contacts/frames only
      EXPECT_EQ(read(f, "/contacts/frames/000000/body_j", true).i,
                (std::vector<long long>{-2, 1, 2, 3}));
      // particles_group: an object reference to /particles/disks
      {
        const hid_t g = H5Gopen2(f, "/connectivity/contacts", H5P_DEFAULT);
        ASSERT_GE(g, 0);
        const hid_t a = H5Aopen(g, "particles_group", H5P_DEFAULT);
        ASSERT_GE(a, 0);
        hobj_ref_t ref;
        ASSERT_GE(H5Aread(a, H5T_STD_REF_OBJ, &ref), 0);
        const hid_t target = H5Rdereference2(g, H5P_DEFAULT, H5R_OBJECT, &ref);
        ASSERT_GE(target, 0);
        char name[64] = {};
        H5Iget_name(target, name, sizeof name);
        EXPECT_STREQ(name, "/particles/disks");
        H5Oclose(target);
        H5Aclose(a);
        H5Gclose(g);
      }
      H5Fclose(f);
    }();
  MPI_Barrier(MPI_COMM_WORLD);
  if (mpi_rank() == 0) fs::remove_all(dir);
}

TEST(H5mdWriter, FlushesObservablesInChunks) {
  const fs::path dir = scratch_dir("flush");
  const fs::path path = dir / "many.h5";
  write_run(path, 600);
  if (mpi_rank() == 0)
    [&] {
      const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      ASSERT_GE(f, 0);
      const Data steps = read(f, "/observables/kinetic_energy/step", true);
      const Data ke = read(f, "/observables/kinetic_energy/value");
      ASSERT_EQ(steps.i.size(), 600u);
      ASSERT_EQ(ke.d.size(), 600u);
      for (int r = 0; r < 600; ++r) {
        EXPECT_EQ(steps.i[r], 10 * (r + 1));
        EXPECT_DOUBLE_EQ(ke.d[r], 0.5 * r);
      }
      EXPECT_EQ(read(f, "/observables/walls/bottom/force/value").dims,
                (std::vector<hsize_t>{600, 2}));
      H5Fclose(f);
    }();
  MPI_Barrier(MPI_COMM_WORLD);
  if (mpi_rank() == 0) fs::remove_all(dir);
}

TEST(H5mdWriter, DestroyedWithoutCloseLeavesNoFile) {
  const fs::path dir = scratch_dir("noclose");
  const fs::path path = dir / "run.h5";
  {
    talus::io::H5mdWriter w(make_info(path), MPI_COMM_WORLD);
    const auto d = make_disks(0);
    w.write_static(d);
    w.write_frame(0, 0.0, d);
    MPI_Barrier(MPI_COMM_WORLD);
    if (mpi_rank() == 0) {
      EXPECT_TRUE(fs::exists(path.string() + ".tmp"));
    }
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (mpi_rank() == 0) {
    EXPECT_FALSE(fs::exists(path));
    EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
    EXPECT_FALSE(fs::exists(dir / "run.xdmf"));
    fs::remove_all(dir);
  }
}

TEST(H5mdWriter, ExistingFileIsUntouchedWithoutClose) {
  const fs::path dir = scratch_dir("existing");
  const fs::path path = dir / "run.h5";
  if (mpi_rank() == 0) std::ofstream(path) << "previous run";
  MPI_Barrier(MPI_COMM_WORLD);
  {
    talus::io::H5mdWriter w(make_info(path), MPI_COMM_WORLD);
    const auto d = make_disks(0);
    w.write_frame(0, 0.0, d);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (mpi_rank() == 0) {
    EXPECT_EQ(slurp(path), "previous run");
    EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
    fs::remove_all(dir);
  }
}

TEST(H5mdWriter, UnwritablePathThrowsARuntimeErrorNamingTheFile) {
  const fs::path dir = scratch_dir("bad");
  const fs::path path = dir / "no_such_dir" / "run.h5";
  try {
    talus::io::H5mdWriter w(make_info(path), MPI_COMM_WORLD);
    FAIL() << "expected a RuntimeError";
  } catch (const talus::RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (mpi_rank() == 0) fs::remove_all(dir);
}

TEST(H5mdWriter, BadGlobalIdsThrowOnEveryRank) {
  const fs::path dir = scratch_dir("badid");
  const fs::path path = dir / "run.h5";
  talus::io::H5mdWriter w(make_info(path), MPI_COMM_WORLD);
  talus::bodies::DiskStore d;
  if (mpi_rank() == 0) d.add(1000, Vec2(0, 0), 0.1, 1.0, 0);
  EXPECT_THROW(w.write_frame(0, 0.0, d), talus::RuntimeError);
  MPI_Barrier(MPI_COMM_WORLD);
  if (mpi_rank() == 0) fs::remove_all(dir);
}

TEST(H5mdWriter, NoDisksAndNoContacts) {
  const fs::path dir = scratch_dir("empty");
  const fs::path path = dir / "empty.h5";
  {
    talus::io::H5mdWriter w(make_info(path), MPI_COMM_WORLD);
    const talus::bodies::DiskStore d;
    w.write_static(d);
    w.write_frame(0, 0.0, d);
    w.write_contacts(0, 0.0, talus::contacts::ContactList{}, d);
    w.append_observables(make_report(0), {});
    w.close();
  }
  if (mpi_rank() == 0)
    [&] {
      const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      ASSERT_GE(f, 0);
      EXPECT_EQ(read(f, "/particles/disks/position/value").dims, (std::vector<hsize_t>{1, 0, 2}));
      EXPECT_EQ(read(f, "/contacts/frames/000000/force").dims, (std::vector<hsize_t>{0, 2}));
      EXPECT_EQ(read(f, "/observables/n_active/value", true).i, (std::vector<long long>{50}));
      H5Fclose(f);
      fs::remove_all(dir);
    }();
}

TEST(H5mdWriter, PythonToolsAcceptTheFileAndTheXdmf) {
  const fs::path dir = scratch_dir("python");
  const fs::path path = dir / "run.h5";
  write_run(path);
  if (mpi_rank() == 0) {
    const std::string tools = std::string(TALUS_SOURCE_DIR) + "/tools/";
    const std::string py = TALUS_PYTHON;
    EXPECT_EQ(run_command(py + " " + tools + "check_output.py " + path.string() + " > " +
                          (dir / "check.txt").string() + " 2>&1"),
              0)
        << slurp(dir / "check.txt");
    const std::string summary = slurp(dir / "check.txt");
    EXPECT_NE(summary.find("disks: 7"), std::string::npos) << summary;
    EXPECT_NE(summary.find("xdmf: ok"), std::string::npos) << summary;
    // the XDMF parses as XML
    const std::string xml = dir.string() + "/run.xdmf";
    EXPECT_EQ(run_command(py +
                          " -c \"import sys, xml.etree.ElementTree as E; "
                          "r = E.parse(sys.argv[1]).getroot(); "
                          "sys.exit(0 if len(r.findall('.//Grid[@GridType=\\\"Uniform\\\"]'))"
                          " == 2 else 1)\" " +
                          xml),
              0);
    const fs::path png = dir / "run.png";
    EXPECT_EQ(run_command(py + " " + tools + "plot_run.py " + path.string() + " -o " +
                          png.string() + " > " + (dir / "plot.txt").string() + " 2>&1"),
              0)
        << slurp(dir / "plot.txt");
    EXPECT_TRUE(fs::exists(png));
    EXPECT_GT(fs::file_size(png), 1000u);
    fs::remove_all(dir);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

}  // namespace
