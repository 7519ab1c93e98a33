#include "talus/prep/sample_file.hpp"

#include <hdf5.h>

#include <cstdio>
#include <filesystem>
#include <utility>

#include "talus/core/error.hpp"

namespace talus::prep {

namespace {

constexpr const char* kFormat = "talus prepared sample";
constexpr std::int64_t kFormatVersion = 1;

/// Owns an HDF5 id.
class Id {
 public:
  using Closer = herr_t (*)(hid_t);
  Id(hid_t id, Closer c) : id_(id), close_(c) {}
  ~Id() {
    if (id_ >= 0) close_(id_);
  }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  Closer close_;
};

/// Turns off the HDF5 error printout for the lifetime of the object.
class QuietErrors {
 public:
  QuietErrors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

struct Writer {
  hid_t file;
  std::string path;
  void check(herr_t status, const std::string& what) const {
    if (status < 0) throw RuntimeError("cannot write " + what + " to " + path);
  }
  void attr_str(hid_t obj, const char* name, const std::string& value) const {
    Id type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), std::max<std::size_t>(value.size(), 1));
    H5Tset_cset(type.get(), H5T_CSET_UTF8);
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id a(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok()) throw RuntimeError(std::string("cannot create attribute ") + name + " in " + path);
    const std::string v = value.empty() ? std::string(1, '\0') : value;
    check(H5Awrite(a.get(), type.get(), v.data()), name);
  }
  void attr_f64(hid_t obj, const char* name, double value) const {
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id a(H5Acreate2(obj, name, H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok()) throw RuntimeError(std::string("cannot create attribute ") + name + " in " + path);
    check(H5Awrite(a.get(), H5T_NATIVE_DOUBLE, &value), name);
  }
  void attr_i64(hid_t obj, const char* name, std::int64_t value) const {
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id a(H5Acreate2(obj, name, H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok()) throw RuntimeError(std::string("cannot create attribute ") + name + " in " + path);
    check(H5Awrite(a.get(), H5T_NATIVE_INT64, &value), name);
  }
  void dataset(const char* name, hid_t file_type, hid_t mem_type, std::vector<hsize_t> dims,
               const void* data, const char* unit) const {
    Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    Id d(H5Dcreate2(file, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
         H5Dclose);
    if (!d.ok()) throw RuntimeError(std::string("cannot create dataset ") + name + " in " + path);
    if (dims[0] > 0) check(H5Dwrite(d.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), name);
    if (unit) attr_str(d.get(), "unit", unit);
  }
};

struct Reader {
  hid_t file;
  std::string path;
  [[noreturn]] void bad(const std::string& what) const {
    throw InputError(path + ": not a valid talus prepared sample: " + what);
  }
  bool has(const char* name) const { return H5Lexists(file, name, H5P_DEFAULT) > 0; }
  std::string attr_str(const char* name) const {
    if (H5Aexists(file, name) <= 0) bad(std::string("attribute '") + name + "' is missing");
    Id a(H5Aopen(file, name, H5P_DEFAULT), H5Aclose);
    Id type(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_STRING)
      bad(std::string("attribute '") + name + "' is not a string");
    const std::size_t size = H5Tget_size(type.get());
    std::string out(size, '\0');
    Id mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), size);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
    if (H5Aread(a.get(), mem.get(), out.data()) < 0)
      bad(std::string("cannot read attribute ") + name);
    while (!out.empty() && out.back() == '\0') out.pop_back();
    return out;
  }
  double attr_f64(const char* name) const {
    if (H5Aexists(file, name) <= 0) bad(std::string("attribute '") + name + "' is missing");
    Id a(H5Aopen(file, name, H5P_DEFAULT), H5Aclose);
    double v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0)
      bad(std::string("cannot read attribute ") + name);
    return v;
  }
  std::int64_t attr_i64(const char* name) const {
    if (H5Aexists(file, name) <= 0) bad(std::string("attribute '") + name + "' is missing");
    Id a(H5Aopen(file, name, H5P_DEFAULT), H5Aclose);
    std::int64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0)
      bad(std::string("cannot read attribute ") + name);
    return v;
  }
  /// Reads a dataset of `width` columns; returns its row count.
  template <class T>
  std::vector<T> read(const char* name, hid_t mem_type, hsize_t width) const {
    if (!has(name)) bad(std::string("dataset '") + name + "' is missing");
    Id d(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
    Id space(H5Dget_space(d.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    hsize_t dims[2] = {0, 1};
    H5Sget_simple_extent_dims(space.get(), dims, nullptr);
    if ((width == 1 && rank != 1) || (width > 1 && (rank != 2 || dims[1] != width)))
      bad(std::string("dataset '") + name + "' has the wrong shape");
    std::vector<T> out(dims[0] * width);
    if (dims[0] > 0 && H5Dread(d.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
      bad(std::string("cannot read dataset ") + name);
    return out;
  }
};

}  // namespace

void write_sample(const std::string& path, const PreparedSample& s) {
  TALUS_REQUIRE(s.position.size() == s.radius.size(), "write_sample: positions and radii differ");
  namespace fs = std::filesystem;
  const std::string tmp = path + ".tmp";
  std::error_code ec;
  if (fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path(), ec);
  if (ec) throw RuntimeError("cannot create the folder of " + path + ": " + ec.message());
  try {
    QuietErrors quiet;
    Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file.ok()) throw RuntimeError("cannot create " + tmp);
    Writer w{file.get(), tmp};
    w.attr_str(file.get(), "format", kFormat);
    w.attr_i64(file.get(), "format_version", kFormatVersion);
    w.attr_str(file.get(), "talus_version", s.talus_version);
    w.attr_str(file.get(), "preparation", s.preparation);
    w.attr_str(file.get(), "material", s.material);
    w.attr_f64(file.get(), "density", s.density);
    w.attr_f64(file.get(), "x_left", s.x_left);
    w.attr_f64(file.get(), "x_right", s.x_right);
    w.attr_f64(file.get(), "y_floor", s.y_floor);
    w.attr_f64(file.get(), "y_top", s.y_top);
    w.attr_i64(file.get(), "periodic", s.periodic ? 1 : 0);
    w.attr_f64(file.get(), "packing_fraction", s.packing_fraction);
    w.attr_f64(file.get(), "coordination", s.coordination);
    w.attr_f64(file.get(), "coordination_nonrattler", s.coordination_nonrattler);
    w.attr_i64(file.get(), "relaxation_steps", s.relaxation_steps);
    w.attr_f64(file.get(), "relaxation_time", s.relaxation_time);
    w.attr_f64(file.get(), "deposition_seconds", s.deposition_seconds);
    w.attr_i64(file.get(), "n_disks", static_cast<std::int64_t>(s.radius.size()));
    const hsize_t n = s.radius.size();
    std::vector<double> xy(2 * n);
    for (hsize_t k = 0; k < n; ++k) {
      xy[2 * k] = s.position[k].x();
      xy[2 * k + 1] = s.position[k].y();
    }
    w.dataset("position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {n, 2}, xy.data(), "m");
    w.dataset("radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {n}, s.radius.data(), "m");
    w.dataset("membrane_left", H5T_STD_I64LE, H5T_NATIVE_INT64, {s.membrane_left.size()},
              s.membrane_left.data(), nullptr);
    w.dataset("membrane_right", H5T_STD_I64LE, H5T_NATIVE_INT64, {s.membrane_right.size()},
              s.membrane_right.data(), nullptr);
    w.dataset("loose_left", H5T_STD_I64LE, H5T_NATIVE_INT64, {s.loose_left.size()},
              s.loose_left.data(), nullptr);
    w.dataset("loose_right", H5T_STD_I64LE, H5T_NATIVE_INT64, {s.loose_right.size()},
              s.loose_right.data(), nullptr);
    if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) throw RuntimeError("cannot flush " + tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw RuntimeError("cannot rename " + tmp + " to " + path + ": " + ec.message());
  }
}

PreparedSample read_sample(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw InputError("prepared sample " + path +
                     " not found: make it first with `talus prepare <scene>` (the scene's "
                     "[sample] section says how)");
  QuietErrors quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw InputError(path + ": not an HDF5 file (expected a talus prepared sample)");
  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw InputError("cannot open " + path);
  Reader r{file.get(), path};
  if (H5Aexists(file.get(), "format") <= 0 || r.attr_str("format") != kFormat)
    r.bad("attribute 'format' is not '" + std::string(kFormat) + "'");
  const std::int64_t version = r.attr_i64("format_version");
  if (version != kFormatVersion)
    r.bad("format_version " + std::to_string(version) + " (this talus reads version " +
          std::to_string(kFormatVersion) + ")");
  PreparedSample s;
  s.talus_version = r.attr_str("talus_version");
  s.preparation = r.attr_str("preparation");
  s.material = r.attr_str("material");
  s.density = r.attr_f64("density");
  s.x_left = r.attr_f64("x_left");
  s.x_right = r.attr_f64("x_right");
  s.y_floor = r.attr_f64("y_floor");
  s.y_top = r.attr_f64("y_top");
  s.periodic = r.attr_i64("periodic") != 0;
  s.packing_fraction = r.attr_f64("packing_fraction");
  s.coordination = r.attr_f64("coordination");
  s.coordination_nonrattler = r.attr_f64("coordination_nonrattler");
  s.relaxation_steps = r.attr_i64("relaxation_steps");
  s.relaxation_time = r.attr_f64("relaxation_time");
  s.deposition_seconds = r.attr_f64("deposition_seconds");
  const auto xy = r.read<double>("position", H5T_NATIVE_DOUBLE, 2);
  s.radius = r.read<double>("radius", H5T_NATIVE_DOUBLE, 1);
  if (xy.size() != 2 * s.radius.size()) r.bad("position and radius have different lengths");
  s.position.resize(s.radius.size());
  for (std::size_t k = 0; k < s.radius.size(); ++k) {
    s.position[k] = Vec2(xy[2 * k], xy[2 * k + 1]);
    if (!s.position[k].allFinite() || !(s.radius[k] > 0))
      r.bad("disk " + std::to_string(k) + " has a non-finite position or a radius <= 0");
  }
  s.membrane_left = r.read<std::int64_t>("membrane_left", H5T_NATIVE_INT64, 1);
  s.membrane_right = r.read<std::int64_t>("membrane_right", H5T_NATIVE_INT64, 1);
  s.loose_left = r.read<std::int64_t>("loose_left", H5T_NATIVE_INT64, 1);
  s.loose_right = r.read<std::int64_t>("loose_right", H5T_NATIVE_INT64, 1);
  const auto n = static_cast<std::int64_t>(s.radius.size());
  if (!s.periodic && (s.membrane_left.size() < 2 || s.membrane_right.size() < 2))
    r.bad("a membrane chain has fewer than 2 disks");
  std::vector<char> used(s.radius.size(), 0);
  for (const auto* chain : {&s.membrane_left, &s.membrane_right, &s.loose_left, &s.loose_right})
    for (std::int64_t g : *chain) {
      if (g < 0 || g >= n) r.bad("membrane disk id " + std::to_string(g) + " out of range");
      if (used[static_cast<std::size_t>(g)]++)
        r.bad("disk " + std::to_string(g) + " is listed twice in the membranes");
    }
  for (const auto* chain : {&s.membrane_left, &s.membrane_right})
    for (std::int64_t g : *chain)
      if (g < 0 || g >= n) r.bad("membrane disk id " + std::to_string(g) + " out of range");
  if (r.attr_i64("n_disks") != n) r.bad("attribute n_disks differs from the number of disks");
  return s;
}

}  // namespace talus::prep
