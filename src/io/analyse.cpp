#include "talus/io/analyse.hpp"

#include "talus/h5/hdf5_file.hpp"

#include <hdf5.h>

#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "talus/analysis/contact_sample.hpp"
#include "talus/analysis/fabric.hpp"
#include "talus/analysis/pdf.hpp"
#include "talus/analysis/populations.hpp"
#include "talus/analysis/profile.hpp"
#include "talus/analysis/skeleton.hpp"
#include "talus/analysis/stress.hpp"
#include "talus/contacts/law_table.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/files.hpp"
#include "talus/core/log.hpp"
#include "talus/core/types.hpp"
#include "talus/laws/registry.hpp"

namespace talus::io {

namespace {

namespace fs = std::filesystem;
using analysis::ContactSample;

constexpr Real kNaN = std::numeric_limits<Real>::quiet_NaN();
constexpr int kProfileBins = 20;

template <class... A>
std::string cat(const A&... a) {
  std::ostringstream os;
  os.precision(10);
  (os << ... << a);
  return os.str();
}

std::string index_name(std::int64_t k) {
  char name[32];
  std::snprintf(name, sizeof name, "%06lld", static_cast<long long>(k));
  return name;
}

// ---- HDF5 helpers ----------------------------------------------------------------------------

using h5::Id;
using h5::QuietErrors;

/// Strings of a string-typed attribute or dataset (fixed or variable length), one per element;
/// none for a null dataspace. `read(mem_type, buffer)` reads the whole object.
std::vector<std::string> decode_strings(hid_t type, hid_t space,
                                        const std::function<herr_t(hid_t, void*)>& read,
                                        const std::function<void(const std::string&)>& bad) {
  if (H5Tget_class(type) != H5T_STRING) bad("is not a string");
  if (H5Sget_simple_extent_type(space) == H5S_NULL) return {};
  const hssize_t n_points = H5Sget_simple_extent_npoints(space);
  if (n_points < 0) bad("has a bad dataspace");
  const auto n = static_cast<std::size_t>(n_points);
  std::vector<std::string> out(n);
  if (n == 0) return out;
  Id mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_cset(mem.get(), H5Tget_cset(type));
  if (H5Tis_variable_str(type) > 0) {
    H5Tset_size(mem.get(), H5T_VARIABLE);
    std::vector<char*> buf(n, nullptr);
    if (read(mem.get(), buf.data()) < 0) bad("cannot be read");
    for (std::size_t k = 0; k < n; ++k) {
      if (buf[k]) out[k] = buf[k];
      H5free_memory(buf[k]);
    }
    return out;
  }
  const std::size_t size = H5Tget_size(type);
  if (size == 0) bad("has a zero string size");
  H5Tset_size(mem.get(), size);
  H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
  std::string buf(n * size, '\0');
  if (read(mem.get(), buf.data()) < 0) bad("cannot be read");
  for (std::size_t k = 0; k < n; ++k) {
    std::string s = buf.substr(k * size, size);
    const auto end = s.find('\0');
    if (end != std::string::npos) s.resize(end);
    out[k] = s;
  }
  return out;
}

/// Serial read-only access to the run's file. Missing objects are bad input (InputError: "not
/// a talus output"); failures to read objects that exist are I/O failures (RuntimeError).
class Input {
 public:
  Input(hid_t file, std::string path) : file_(file), path_(std::move(path)) {}

  const std::string& path() const { return path_; }

  [[noreturn]] void bad(const std::string& what) const {
    std::string m = path_;
    m += ": not a valid talus output file: ";
    m += what;
    throw InputError(m);
  }
  [[noreturn]] void io(const std::string& what) const {
    std::string m = "cannot read ";
    m += what;
    m += " in ";
    m += path_;
    throw RuntimeError(m);
  }

  /// Whether a link exists (every intermediate group too).
  bool has(const std::string& name) const {
    std::size_t pos = 0;
    while (true) {
      pos = name.find('/', pos + 1);
      const std::string head = name.substr(0, pos);
      if (H5Lexists(file_, head.c_str(), H5P_DEFAULT) <= 0) return false;
      if (pos == std::string::npos) return true;
    }
  }
  void require(const std::string& name) const {
    if (!has(name)) bad(cat("'/", name, "' is missing"));
  }
  bool has_attr(const std::string& obj, const char* attr) const {
    return has(obj) && H5Aexists_by_name(file_, obj.c_str(), attr, H5P_DEFAULT) > 0;
  }

  Id open_attr(const std::string& obj, const char* attr) const {
    if (!has_attr(obj, attr)) bad(cat("attribute '", attr, "' of '/", obj, "' is missing"));
    Id a(H5Aopen_by_name(file_, obj.c_str(), attr, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok()) io(cat("attribute '", attr, "' of /", obj));
    return a;
  }
  double attr_f64(const std::string& obj, const char* attr) const {
    Id a = open_attr(obj, attr);
    double v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0) io(cat("attribute '", attr, "' of /", obj));
    return v;
  }
  std::int64_t attr_i64(const std::string& obj, const char* attr) const {
    Id a = open_attr(obj, attr);
    std::int64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) io(cat("attribute '", attr, "' of /", obj));
    return v;
  }
  std::vector<double> attr_f64_array(const std::string& obj, const char* attr) const {
    Id a = open_attr(obj, attr);
    Id space(H5Aget_space(a.get()), H5Sclose);
    const hssize_t n = H5Sget_simple_extent_npoints(space.get());
    if (n < 0) io(cat("attribute '", attr, "' of /", obj));
    std::vector<double> v(static_cast<std::size_t>(n));
    if (n > 0 && H5Aread(a.get(), H5T_NATIVE_DOUBLE, v.data()) < 0)
      io(cat("attribute '", attr, "' of /", obj));
    return v;
  }
  std::vector<std::string> attr_strings(const std::string& obj, const char* attr) const {
    Id a = open_attr(obj, attr);
    Id type(H5Aget_type(a.get()), H5Tclose);
    Id space(H5Aget_space(a.get()), H5Sclose);
    const hid_t aid = a.get();
    return decode_strings(
        type.get(), space.get(), [aid](hid_t mem, void* buf) { return H5Aread(aid, mem, buf); },
        [&](const std::string& what) {
          bad(cat("attribute '", attr, "' of '/", obj, "' ", what));
        });
  }
  std::string attr_str(const std::string& obj, const char* attr) const {
    const auto v = attr_strings(obj, attr);
    return v.empty() ? std::string() : v.front();
  }
  std::string text(const std::string& name) const {
    require(name);
    Id d(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.ok()) io(cat("dataset /", name));
    Id type(H5Dget_type(d.get()), H5Tclose);
    Id space(H5Dget_space(d.get()), H5Sclose);
    const hid_t did = d.get();
    const auto v = decode_strings(
        type.get(), space.get(),
        [did](hid_t mem, void* buf) {
          return H5Dread(did, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
        },
        [&](const std::string& what) { bad(cat("dataset '/", name, "' ", what)); });
    return v.empty() ? std::string() : v.front();
  }

  std::vector<hsize_t> dims(const std::string& name) const {
    require(name);
    Id d(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.ok()) io(cat("dataset /", name));
    Id space(H5Dget_space(d.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0) io(cat("the dataspace of /", name));
    std::vector<hsize_t> out(static_cast<std::size_t>(rank));
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), out.data(), nullptr);
    return out;
  }

  /// The whole dataset; its shape must be [rows, inner...] with the given inner dimensions.
  template <class T>
  std::vector<T> read(const std::string& name, hid_t mem_type,
                      const std::vector<hsize_t>& inner = {}) const {
    const std::vector<hsize_t> d = dims(name);
    check_shape(name, d, inner);
    hsize_t count = 1;
    for (hsize_t x : d) count *= x;
    std::vector<T> out(static_cast<std::size_t>(count));
    if (count == 0) return out;
    Id ds(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok() || H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
      io(cat("dataset /", name));
    return out;
  }

  /// Row `row` of a dataset [rows, inner...] (doubles).
  std::vector<double> read_row(const std::string& name, hsize_t row,
                               const std::vector<hsize_t>& inner) const {
    const std::vector<hsize_t> d = dims(name);
    check_shape(name, d, inner);
    if (row >= d[0]) bad(cat("'/", name, "' has no row ", row));
    std::vector<hsize_t> start(d.size(), 0), count = d;
    start[0] = row;
    count[0] = 1;
    hsize_t n = 1;
    for (std::size_t k = 1; k < d.size(); ++k) n *= d[k];
    std::vector<double> out(static_cast<std::size_t>(n));
    if (n == 0) return out;
    Id ds(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) io(cat("dataset /", name));
    Id fspace(H5Dget_space(ds.get()), H5Sclose);
    if (H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                            nullptr) < 0)
      io(cat("row ", row, " of /", name));
    Id mspace(H5Screate_simple(1, &n, nullptr), H5Sclose);
    if (H5Dread(ds.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), H5P_DEFAULT, out.data()) <
        0)
      io(cat("row ", row, " of /", name));
    return out;
  }

  /// Names of the links in a group, in name order.
  std::vector<std::string> children(const std::string& group) const {
    require(group);
    Id g(H5Gopen2(file_, group.c_str(), H5P_DEFAULT), H5Gclose);
    if (!g.ok()) bad(cat("'/", group, "' is not a group"));
    H5G_info_t info;
    if (H5Gget_info(g.get(), &info) < 0) io(cat("group /", group));
    std::vector<std::string> out;
    for (hsize_t k = 0; k < info.nlinks; ++k) {
      const ssize_t len =
          H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
      if (len < 0) io(cat("the links of /", group));
      std::string name(static_cast<std::size_t>(len) + 1, '\0');
      H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, k, name.data(), name.size(),
                         H5P_DEFAULT);
      name.resize(static_cast<std::size_t>(len));
      out.push_back(name);
    }
    return out;
  }

 private:
  void check_shape(const std::string& name, const std::vector<hsize_t>& d,
                   const std::vector<hsize_t>& inner) const {
    bool ok = d.size() == inner.size() + 1;
    for (std::size_t k = 0; ok && k < inner.size(); ++k) ok = d[k + 1] == inner[k];
    if (!ok) {
      std::ostringstream os;
      os << "'/" << name << "' has the shape [";
      for (std::size_t k = 0; k < d.size(); ++k) os << (k ? ", " : "") << d[k];
      os << "], expected [rows";
      for (hsize_t x : inner) os << ", " << x;
      os << "]";
      bad(os.str());
    }
  }

  hid_t file_;
  std::string path_;
};

/// Serial writer of the analysis file.
class Output {
 public:
  explicit Output(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& what) const {
    std::string m = "cannot write ";
    m += what;
    m += " to ";
    m += path_;
    throw RuntimeError(m);
  }

  Id group(hid_t parent, const std::string& name) const {
    Id g(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (!g.ok()) fail(cat("group ", name));
    return g;
  }

  void attr_f64(hid_t obj, const char* name, double v) const {
    attr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v);
  }
  void attr_i64(hid_t obj, const char* name, std::int64_t v) const {
    attr(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &v);
  }
  void attr_str(hid_t obj, const char* name, const std::string& v) const {
    Id type = string_type(v.size());
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id a(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok()) fail(cat("attribute ", name));
    std::string padded = v;
    padded.resize(std::max<std::size_t>(v.size(), 1), '\0');
    if (H5Awrite(a.get(), type.get(), padded.data()) < 0) fail(cat("attribute ", name));
  }

  void f64(hid_t loc, const char* name, const std::vector<hsize_t>& dims,
           const double* data) const {
    dataset(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, dims, data);
  }
  void f64(hid_t loc, const char* name, const std::vector<double>& v) const {
    f64(loc, name, {v.size()}, v.data());
  }
  void i64(hid_t loc, const char* name, const std::vector<std::int64_t>& v) const {
    dataset(loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, {v.size()}, v.data());
  }
  void u8(hid_t loc, const char* name, const std::vector<std::uint8_t>& v) const {
    dataset(loc, name, H5T_STD_U8LE, H5T_NATIVE_UINT8, {v.size()}, v.data());
  }
  void strings(hid_t loc, const char* name, const std::vector<std::string>& v) const {
    std::size_t len = 1;
    for (const auto& s : v) len = std::max(len, s.size());
    std::string buf(len * v.size(), '\0');
    for (std::size_t k = 0; k < v.size(); ++k) std::copy(v[k].begin(), v[k].end(), &buf[k * len]);
    Id type = string_type(len);
    dataset(loc, name, type.get(), type.get(), {v.size()}, buf.data());
  }

 private:
  Id string_type(std::size_t size) const {
    Id t(H5Tcopy(H5T_C_S1), H5Tclose);
    if (!t.ok() || H5Tset_size(t.get(), std::max<std::size_t>(size, 1)) < 0 ||
        H5Tset_strpad(t.get(), H5T_STR_NULLPAD) < 0 || H5Tset_cset(t.get(), H5T_CSET_UTF8) < 0)
      fail("a string type");
    return t;
  }
  void attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, const void* v) const {
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id a(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok() || H5Awrite(a.get(), mem_type, v) < 0) fail(cat("attribute ", name));
  }
  void dataset(hid_t loc, const char* name, hid_t file_type, hid_t mem_type,
               const std::vector<hsize_t>& dims, const void* data) const {
    Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    Id d(H5Dcreate2(loc, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
         H5Dclose);
    if (!d.ok()) fail(cat("dataset ", name));
    hsize_t n = 1;
    for (hsize_t x : dims) n *= x;
    if (n > 0 && H5Dwrite(d.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
      fail(cat("dataset ", name));
  }

  std::string path_;
};

// ---- the run ---------------------------------------------------------------------------------

/// A pair law of the run's scene: the law parts' parameters (laws/registry.hpp), read from the
/// resolved scene text.
using Law = contacts::PairLaw;

struct Snapshot {
  std::int64_t index = 0;  ///< NNNNNN
  std::string group;       ///< contacts/frames/NNNNNN
  std::int64_t step = 0;
  Real time = 0;
  std::optional<std::size_t> frame;  ///< the particle frame of the same step
};

/// What the analysis needs from the run's file, besides the per-frame data.
struct Run {
  std::int64_t n = 0;  ///< disks
  std::vector<Real> radius;
  std::vector<int> material;  ///< per disk
  std::vector<std::int64_t> frame_step;
  bool periodic = false;
  Real x_min = 0, period = 0;
  std::vector<std::string> materials, walls;  ///< names; walls: their group names
  std::vector<int> wall_material;             ///< per wall, -1 when unknown
  std::vector<Law> laws;                      ///< materials^2
  bool any_law = false;
  std::vector<std::int64_t> obs_step;  ///< observables rows
  std::vector<Snapshot> snapshots;
  /// periodic_walls: the floor and top walls' indices and mean initial y.
  bool periodic_walls = false;
  std::size_t floor = 0, top = 0;
  Real floor_y0 = 0, top_y0 = 0;

  const Law* law(int a, int b) const {
    const int m = static_cast<int>(materials.size());
    if (a < 0 || b < 0 || a >= m || b >= m) return nullptr;
    const Law& l = laws[static_cast<std::size_t>(a * m + b)];
    return l.defined ? &l : nullptr;
  }
  Real min_image(Real dx) const {
    return periodic && period > 0 ? dx - period * std::round(dx / period) : dx;
  }
};

std::string sanitized_wall_name(std::string name, std::size_t k) {
  if (name.empty()) name = cat("wall_", k);
  std::replace(name.begin(), name.end(), '/', '_');
  return name;
}

int find_name(const std::vector<std::string>& names, const std::string& n) {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == n) return static_cast<int>(k);
  return -1;
}

/// Mean y of the wall's initial points, if its geometry group is there.
std::optional<Real> wall_y0(const Input& in, const std::string& wall) {
  const std::string name = cat("parameters/walls/", wall, "/points");
  if (!in.has(name)) return std::nullopt;
  const auto p = in.read<double>(name, H5T_NATIVE_DOUBLE, {2});
  if (p.empty()) return std::nullopt;
  Real y = 0;
  for (std::size_t k = 0; k < p.size() / 2; ++k) y += p[2 * k + 1];
  return y / static_cast<Real>(p.size() / 2);
}

void read_laws(const Input& in, Run& run) {
  const std::string text = in.text("parameters/scene");
  toml::table scene;
  try {
    scene = toml::parse(std::string_view(text), std::string_view("parameters/scene"));
  } catch (const toml::parse_error& e) {
    in.bad(cat("the scene text '/parameters/scene' is not valid TOML: ", e.description()));
  }
  if (run.materials.empty()) {
    if (const auto* ms = scene["materials"].as_array())
      for (const auto& m : *ms)
        if (const auto* t = m.as_table())
          run.materials.push_back((*t)["name"].value_or(std::string()));
  }
  const std::size_t m = run.materials.size();
  run.laws.assign(m * m, Law{});
  if (const auto* ls = scene["laws"].as_array()) {
    for (const auto& node : *ls) {
      const auto* t = node.as_table();
      if (!t) continue;
      const int a = find_name(run.materials, (*t)["a"].value_or(std::string()));
      const int b = find_name(run.materials, (*t)["b"].value_or(std::string()));
      if (a < 0 || b < 0) {
        log::warning(cat(in.path(), ": a [[laws]] entry of the scene names an unknown material"));
        continue;
      }
      Law l;
      laws::for_each_parameter(l, [&](const auto& p, Real& value) {
        value = (*t)[p.key].value_or(value);  // the resolved text has every key
      });
      l.defined = true;
      run.laws[static_cast<std::size_t>(a) * m + static_cast<std::size_t>(b)] = l;
      run.laws[static_cast<std::size_t>(b) * m + static_cast<std::size_t>(a)] = l;
      run.any_law = true;
    }
  }
  // Wall materials: parameters/walls/<name> attribute `material`, else the scene's [[walls]].
  const auto* scene_walls = scene["walls"].as_array();
  run.wall_material.assign(run.walls.size(), -1);
  for (std::size_t w = 0; w < run.walls.size(); ++w) {
    const std::string g = cat("parameters/walls/", run.walls[w]);
    if (in.has_attr(g, "material")) {
      run.wall_material[w] = static_cast<int>(in.attr_i64(g, "material"));
    } else if (scene_walls && w < scene_walls->size()) {
      if (const auto* t = (*scene_walls)[w].as_table())
        run.wall_material[w] = find_name(run.materials, (*t)["material"].value_or(std::string()));
    }
  }
}

Run read_run(const Input& in) {
  for (const char* name : {"particles/disks/position/value", "particles/disks/position/step",
                           "particles/disks/radius", "contacts/frames", "parameters"})
    in.require(name);
  Run run;
  run.radius = in.read<double>("particles/disks/radius", H5T_NATIVE_DOUBLE);
  run.n = static_cast<std::int64_t>(run.radius.size());
  if (run.n == 0) in.bad("it has no disks");
  const auto n = static_cast<hsize_t>(run.n);
  if (in.has("particles/disks/material")) {
    run.material = in.read<int>("particles/disks/material", H5T_NATIVE_INT);
    if (run.material.size() != run.radius.size())
      in.bad("'/particles/disks/material' and '/particles/disks/radius' differ in length");
  } else {
    run.material.assign(run.radius.size(), 0);
  }
  run.frame_step = in.read<std::int64_t>("particles/disks/position/step", H5T_NATIVE_INT64);
  const auto pd = in.dims("particles/disks/position/value");
  if (pd.size() != 3 || pd[1] != n || pd[2] != 2 || pd[0] < run.frame_step.size())
    in.bad("'/particles/disks/position/value' is not [frames, N, 2]");
  if (run.frame_step.empty()) in.bad("it has no particle frame");

  if (in.has_attr("particles/disks/box", "boundary")) {
    const auto b = in.attr_strings("particles/disks/box", "boundary");
    run.periodic = !b.empty() && b[0] == "periodic";
  }
  if (run.periodic) {
    const auto r = in.attr_f64_array("particles/disks/box", "x_range");
    if (r.size() != 2 || !(r[1] > r[0])) in.bad("'/particles/disks/box' has a bad x_range");
    run.x_min = r[0];
    run.period = r[1] - r[0];
  }

  if (in.has_attr("parameters", "materials"))
    run.materials = in.attr_strings("parameters", "materials");
  if (in.has_attr("parameters", "wall_names")) {
    const auto names = in.attr_strings("parameters", "wall_names");
    for (std::size_t k = 0; k < names.size(); ++k)
      run.walls.push_back(sanitized_wall_name(names[k], k));
  }
  read_laws(in, run);
  if (in.has("observables/n_contacts/step"))
    run.obs_step = in.read<std::int64_t>("observables/n_contacts/step", H5T_NATIVE_INT64);

  // Contact snapshots, matched to the particle frames by step.
  std::map<std::int64_t, std::size_t> frame_of_step;
  for (std::size_t f = 0; f < run.frame_step.size(); ++f)
    frame_of_step.emplace(run.frame_step[f], f);
  for (const std::string& name : in.children("contacts/frames")) {
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) {
      log::warning(cat(in.path(), ": ignoring '/contacts/frames/", name, "' (not NNNNNN)"));
      continue;
    }
    Snapshot s;
    s.index = std::stoll(name);
    s.group = cat("contacts/frames/", name);
    s.step = in.attr_i64(s.group, "step");
    s.time = in.attr_f64(s.group, "time");
    const auto it = frame_of_step.find(s.step);
    if (it != frame_of_step.end()) s.frame = it->second;
    run.snapshots.push_back(s);
  }
  std::sort(run.snapshots.begin(), run.snapshots.end(),
            [](const Snapshot& a, const Snapshot& b) { return a.index < b.index; });
  if (run.snapshots.empty()) {
    std::string m = in.path();
    m += ": no contact snapshot in '/contacts/frames' (the run wrote none: see output.frame_every "
         "and output.contacts_every)";
    throw InputError(m);
  }

  // Volume method.
  const int floor = find_name(run.walls, "floor"), top = find_name(run.walls, "top");
  if (run.periodic && floor >= 0 && top >= 0) {
    const auto yf = wall_y0(in, run.walls[static_cast<std::size_t>(floor)]);
    const auto yt = wall_y0(in, run.walls[static_cast<std::size_t>(top)]);
    if (yf && yt) {
      run.periodic_walls = true;
      run.floor = static_cast<std::size_t>(floor);
      run.top = static_cast<std::size_t>(top);
      run.floor_y0 = *yf;
      run.top_y0 = *yt;
    } else {
      log::warning(cat(in.path(),
                       ": the floor or top wall has no '/parameters/walls/<name>/points'",
                       "; the volume is the disks' bounding box"));
    }
  }
  return run;
}

/// Which snapshots to analyse (indices into run.snapshots).
std::vector<std::size_t> select(const Run& run, const std::string& spec, const std::string& path) {
  auto no_frame = [&](const Snapshot& s) {
    std::string m = path;
    m += cat(": contact snapshot ", index_name(s.index), " (step ", s.step,
             ") has no particle frame of the same step");
    return InputError(m);
  };
  std::vector<std::size_t> out;
  if (spec == "last") {
    const Snapshot& s = run.snapshots.back();
    if (!s.frame) throw no_frame(s);
    out.push_back(run.snapshots.size() - 1);
  } else if (spec == "all") {
    for (std::size_t k = 0; k < run.snapshots.size(); ++k) {
      if (run.snapshots[k].frame)
        out.push_back(k);
      else
        log::warning(cat(path, ": skipping contact snapshot ", index_name(run.snapshots[k].index),
                         " (step ", run.snapshots[k].step, "): no particle frame of that step"));
    }
    if (out.empty()) {
      std::string m = path;
      m += ": no contact snapshot has a particle frame of the same step";
      throw InputError(m);
    }
  } else {
    std::stringstream ss(spec);
    std::string item;
    while (std::getline(ss, item, ',')) {
      const std::int64_t k = std::stoll(item);  // syntax checked by parse_frames
      std::optional<std::size_t> found;
      for (std::size_t q = 0; q < run.snapshots.size(); ++q)
        if (run.snapshots[q].index == k) found = q;
      if (!found) {
        std::string m = path;
        m += cat(": no contact snapshot ", k, " (--frames); the file has ", run.snapshots.size(),
                 " snapshot", run.snapshots.size() == 1 ? "" : "s", ", ",
                 index_name(run.snapshots.front().index), " to ",
                 index_name(run.snapshots.back().index));
        throw InputError(m);
      }
      if (!run.snapshots[*found].frame) throw no_frame(run.snapshots[*found]);
      if (std::find(out.begin(), out.end(), *found) == out.end()) out.push_back(*found);
    }
  }
  return out;
}

/// Checks the --frames syntax: last, all, or a comma list of non-negative integers.
void parse_frames(const std::string& spec) {
  if (spec == "last" || spec == "all") return;
  bool ok = !spec.empty() && spec.back() != ',';
  std::stringstream ss(spec);
  std::string item;
  while (ok && std::getline(ss, item, ',')) {
    ok = !item.empty() && item.size() <= 12 &&
         item.find_first_not_of("0123456789") == std::string::npos;
  }
  if (!ok) {
    std::string m = "bad --frames '";
    m += spec;
    m += "': expected last, all or a comma list of contact snapshot indices (e.g. 0,3,7)";
    throw InputError(m);
  }
}

/// x - x_0 per disk at particle frame f; periodic: unwrapped over the consecutive frames.
class Displacement {
 public:
  Displacement(const Input& in, const Run& run) : in_(in), run_(run) {}

  std::vector<Real> at(std::size_t f) {
    const std::vector<hsize_t> inner{static_cast<hsize_t>(run_.n), 2};
    const std::string name = "particles/disks/position/value";
    if (x0_.empty()) x0_ = xs(in_.read_row(name, 0, inner));
    if (!run_.periodic) {
      std::vector<Real> x = xs(in_.read_row(name, f, inner));
      for (std::size_t k = 0; k < x.size(); ++k) x[k] -= x0_[k];
      return x;
    }
    if (frame_ > f || acc_.empty()) {
      frame_ = 0;
      prev_ = x0_;
      acc_.assign(x0_.size(), 0.0);
    }
    while (frame_ < f) {
      ++frame_;
      const std::vector<Real> x = xs(in_.read_row(name, frame_, inner));
      for (std::size_t k = 0; k < x.size(); ++k) acc_[k] += run_.min_image(x[k] - prev_[k]);
      prev_ = x;
    }
    return acc_;
  }

 private:
  static std::vector<Real> xs(const std::vector<double>& xy) {
    std::vector<Real> x(xy.size() / 2);
    for (std::size_t k = 0; k < x.size(); ++k) x[k] = xy[2 * k];
    return x;
  }
  const Input& in_;
  const Run& run_;
  std::vector<Real> x0_, prev_, acc_;
  std::size_t frame_ = 0;
};

/// y of wall w (mean of its initial points + displacement at the observables row of `step`).
Real wall_y(const Input& in, const Run& run, std::size_t w, Real y0, std::int64_t step) {
  if (run.obs_step.empty()) return y0;
  std::size_t best = 0;
  for (std::size_t r = 1; r < run.obs_step.size(); ++r)
    if (std::llabs(run.obs_step[r] - step) < std::llabs(run.obs_step[best] - step)) best = r;
  const std::string name = cat("observables/walls/", run.walls[w], "/position/value");
  if (!in.has(name)) return y0;
  const auto d = in.dims(name);
  if (d.empty() || best >= d[0]) return y0;  // rows not flushed
  return y0 + in.read_row(name, best, {2})[1];
}

void write_pdf(const Output& out, hid_t parent, const char* name,
               const std::vector<ContactSample>& contacts, analysis::Quantity q, Real& alpha,
               Real& beta) {
  analysis::SampleFilter filter;
  filter.quantity = q;
  analysis::MeanAccumulator mean(filter);
  for (const auto& c : contacts) mean.add(c);
  const Real m = mean.mean();
  const analysis::PdfBins bins = analysis::PdfBins::hybrid();
  analysis::PdfResult r;
  if (m > 0 && std::isfinite(m)) {
    r = analysis::compute_pdf(contacts, filter, bins);
  } else {
    const auto& e = bins.edges();
    r.edges = e;
    for (std::size_t k = 0; k + 1 < e.size(); ++k) r.centers.push_back(0.5 * (e[k] + e[k + 1]));
    r.density.assign(r.centers.size(), 0.0);
    r.counts.assign(r.centers.size(), 0);
    r.alpha = r.alpha_error = r.beta = r.beta_error = kNaN;
  }
  Id g = out.group(parent, name);
  out.f64(g.get(), "centers", r.centers);
  out.f64(g.get(), "density", r.density);
  out.i64(g.get(), "counts", r.counts);
  out.f64(g.get(), "edges", r.edges);
  out.attr_i64(g.get(), "total", r.total);
  out.attr_i64(g.get(), "below", r.below);
  out.attr_i64(g.get(), "above", r.above);
  out.attr_f64(g.get(), "mean", m);
  out.attr_f64(g.get(), "alpha", r.alpha);
  out.attr_f64(g.get(), "alpha_err", r.alpha_error);
  out.attr_f64(g.get(), "beta", r.beta);
  out.attr_f64(g.get(), "beta_err", r.beta_error);
  alpha = r.alpha;
  beta = r.beta;
}

struct Warnings {
  bool no_law = false, no_wall_material = false;
};

/// Analyses one snapshot and writes frames/NNNNNN; prints its line.
void analyse_snapshot(const Input& in, const Run& run, const Snapshot& snap, Displacement& disp,
                      const Output& out, hid_t frames, Warnings& warned) {
  const std::size_t f = *snap.frame;
  const auto n = static_cast<std::size_t>(run.n);
  const std::vector<hsize_t> inner{n, 2};
  const auto pos = in.read_row("particles/disks/position/value", f, inner);
  std::vector<double> vel(2 * n, 0.0);
  if (in.has("particles/disks/velocity/value"))
    vel = in.read_row("particles/disks/velocity/value", f, inner);

  // Contacts.
  const std::string& g = snap.group;
  const auto bi = in.read<std::int64_t>(g + "/body_i", H5T_NATIVE_INT64);
  const auto bj = in.read<std::int64_t>(g + "/body_j", H5T_NATIVE_INT64);
  const auto normal = in.read<double>(g + "/normal", H5T_NATIVE_DOUBLE, {2});
  // A snapshot with a force window (output.contacts_average): every measure takes the
  // contacts' mean forces over the window, not the impulses of the snapshot's one step.
  const bool windowed = in.has(g + "/force_mean");
  const std::int64_t window_steps = windowed ? in.attr_i64(g, "window_steps") : 1;
  const auto force =
      in.read<double>(g + (windowed ? "/force_mean" : "/force"), H5T_NATIVE_DOUBLE, {2});
  const auto moment =
      in.read<double>(g + (windowed ? "/moment_mean" : "/moment"), H5T_NATIVE_DOUBLE);
  const auto gap = in.read<double>(g + "/gap", H5T_NATIVE_DOUBLE);
  const std::size_t m = bi.size();
  if (bj.size() != m || normal.size() != 2 * m || force.size() != 2 * m || moment.size() != m ||
      gap.size() != m)
    in.bad(cat("the datasets of '/", g, "' differ in length"));
  std::vector<ContactSample> contacts(m);
  for (std::size_t c = 0; c < m; ++c) {
    if (bi[c] < 0 || bi[c] >= run.n) in.bad(cat("'/", g, "/body_i' has a bad disk id ", bi[c]));
    const auto i = static_cast<std::size_t>(bi[c]);
    // The same sample as the protocols' on-the-fly analyses build from the solver's contact.
    analysis::ContactRecord rec;
    rec.i = bi[c];
    rec.j = bj[c];
    rec.wall = bj[c] < 0;
    rec.normal = Vec2(normal[2 * c], normal[2 * c + 1]);
    rec.gap = gap[c];
    rec.radius_i = run.radius[i];
    rec.force = Vec2(force[2 * c], force[2 * c + 1]);
    rec.moment = moment[c];
    int mat_j = -1;
    if (rec.wall) {
      const auto w = static_cast<std::size_t>(-1 - bj[c]);
      if (w < run.wall_material.size()) mat_j = run.wall_material[w];
      if (mat_j < 0 && !warned.no_wall_material) {
        warned.no_wall_material = true;
        log::warning(cat(in.path(), ": the material of wall ", w,
                         " is unknown; its contacts get mu_s = mu_r = 0"));
      }
    } else {
      if (bj[c] >= run.n) in.bad(cat("'/", g, "/body_j' has a bad disk id ", bj[c]));
      const auto j = static_cast<std::size_t>(bj[c]);
      rec.radius_j = run.radius[j];
      mat_j = run.material[j];
    }
    if (const Law* law = run.law(run.material[i], mat_j)) {
      rec.mu_s = law->friction;
      rec.mu_r = law->rolling_friction;
    } else if (mat_j >= 0 && run.any_law && !warned.no_law) {
      warned.no_law = true;
      log::warning(cat(in.path(), ": no law for the materials ", run.material[i], " and ", mat_j,
                       " in the scene; their contacts get mu_s = mu_r = 0"));
    }
    contacts[c] = analysis::make_contact_sample(rec);
  }

  // Volume and the profile's y range.
  Real volume = 0, y_lo = 0, y_hi = 0;
  if (run.periodic_walls) {
    y_lo = wall_y(in, run, run.floor, run.floor_y0, snap.step);
    y_hi = wall_y(in, run, run.top, run.top_y0, snap.step);
    volume = run.period * (y_hi - y_lo);
    if (!(volume > 0))
      in.bad(cat("the top wall is not above the floor at step ", snap.step, " (y ", y_hi,
                 " <= ", y_lo, ")"));
  } else {
    Real x_lo = std::numeric_limits<Real>::infinity(), x_hi = -x_lo;
    y_lo = x_lo;
    y_hi = x_hi;
    for (std::size_t k = 0; k < n; ++k) {
      const Real r = run.radius[k];
      x_lo = std::min(x_lo, pos[2 * k] - r);
      x_hi = std::max(x_hi, pos[2 * k] + r);
      y_lo = std::min(y_lo, pos[2 * k + 1] - r);
      y_hi = std::max(y_hi, pos[2 * k + 1] + r);
    }
    volume = (x_hi - x_lo) * (y_hi - y_lo);
    if (!(volume > 0) || !std::isfinite(volume))
      in.bad(cat("the disks' bounding box at step ", snap.step, " has no area"));
  }

  // Estimators.
  analysis::StressAccumulator stress_acc(analysis::WallPolicy::include);
  analysis::PopulationAccumulator pop_acc{analysis::PopulationSettings{}};
  for (const auto& c : contacts) {
    stress_acc.add(c);
    pop_acc.add(c);
  }
  const analysis::Stress st = stress_acc.result(volume);
  const analysis::PopulationResult po = pop_acc.result(volume);
  const analysis::SkeletonResult sk = analysis::compute_skeleton(run.radius, contacts, volume);
  bool any_force = false;
  Real sum_fn = 0;
  std::int64_t n_fn = 0;
  for (const auto& c : contacts)
    if (analysis::force_carrying(c)) {
      any_force = true;
      sum_fn += c.fn;
      ++n_fn;
    }
  analysis::FabricResult fa;
  const analysis::FabricSettings fabric_settings{};
  if (any_force) {
    fa = analysis::compute_fabric(contacts, fabric_settings);
  } else {
    // No force: the empty accumulator's result (NaN fabrics, empty classes and networks);
    // the major stress direction of a zero stress is undefined too.
    fa = analysis::FabricAccumulator(1, fabric_settings).result();
    fa.stress_angle = kNaN;
  }
  const Real mean_fn = n_fn > 0 ? sum_fn / static_cast<Real>(n_fn) : kNaN;

  const std::vector<Real> dx = disp.at(f);
  analysis::ProfileAccumulator prof_v(y_lo, y_hi, kProfileBins);
  analysis::ProfileAccumulator prof_d(y_lo, y_hi, kProfileBins);
  for (std::size_t k = 0; k < n; ++k) {
    const Real w = kPi * run.radius[k] * run.radius[k];
    prof_v.add(pos[2 * k + 1], vel[2 * k], w);
    prof_d.add(pos[2 * k + 1], dx[k], w);
  }
  const analysis::ProfileResult pv = prof_v.result();
  const analysis::ProfileResult pd = prof_d.result();

  // Output.
  Id fg = out.group(frames, index_name(snap.index));
  out.attr_i64(fg.get(), "step", snap.step);
  out.attr_f64(fg.get(), "time", snap.time);
  out.attr_f64(fg.get(), "volume", volume);
  out.attr_i64(fg.get(), "n_disks", run.n);
  out.attr_i64(fg.get(), "n_contacts", static_cast<std::int64_t>(m));
  out.attr_i64(fg.get(), "force_window_steps", window_steps);
  {
    Id sg = out.group(fg.get(), "stress");
    const double sigma[4] = {st.sigma(0, 0), st.sigma(0, 1), st.sigma(1, 0), st.sigma(1, 1)};
    out.f64(sg.get(), "sigma", {2, 2}, sigma);
    out.attr_f64(sg.get(), "p", st.p);
    out.attr_f64(sg.get(), "q", st.q);
    out.attr_f64(sg.get(), "mu_star", st.mu_star);
    out.attr_f64(sg.get(), "sigma1", st.sigma1);
    out.attr_f64(sg.get(), "sigma2", st.sigma2);
    out.attr_f64(sg.get(), "angle", st.angle);
  }
  {
    Id pg = out.group(fg.get(), "populations");
    std::vector<std::string> names;
    std::vector<std::int64_t> count;
    std::vector<double> fraction, mu;
    for (int p = 0; p < analysis::kPopulationCount; ++p) {
      const auto pop = static_cast<analysis::Population>(p);
      names.push_back(analysis::population_name(pop));
      count.push_back(po[pop].count);
      fraction.push_back(po[pop].fraction);
      mu.push_back(po[pop].mu_star);
    }
    out.strings(pg.get(), "names", names);
    out.i64(pg.get(), "count", count);
    out.f64(pg.get(), "fraction", fraction);
    out.f64(pg.get(), "mu_star", mu);
    out.attr_f64(pg.get(), "mu_star_other", po.other.mu_star);
    out.attr_f64(pg.get(), "k", po.k);
    out.attr_i64(pg.get(), "force_carrying", po.force_carrying);
  }
  {
    Id kg = out.group(fg.get(), "skeleton");
    out.attr_f64(kg.get(), "z", sk.z);
    out.attr_f64(kg.get(), "z_skeleton", sk.z_skeleton);
    out.attr_f64(kg.get(), "floating_fraction", sk.floating_fraction);
    out.attr_f64(kg.get(), "nu", sk.nu);
    out.attr_f64(kg.get(), "nu_skeleton", sk.nu_skeleton);
    out.u8(kg.get(), "mask", sk.in_skeleton);
  }
  Real alpha = kNaN, beta = kNaN;
  {
    Id pg = out.group(fg.get(), "pdf");
    write_pdf(out, pg.get(), "fn", contacts, analysis::Quantity::normal_force, alpha, beta);
    Real a2 = 0, b2 = 0;
    write_pdf(out, pg.get(), "ft", contacts, analysis::Quantity::tangential_force, a2, b2);
    write_pdf(out, pg.get(), "moment", contacts, analysis::Quantity::moment, a2, b2);
  }
  {
    Id ag = out.group(fg.get(), "fabric");
    out.attr_f64(ag.get(), "a", fa.a);
    out.attr_f64(ag.get(), "theta", fa.theta);
    out.attr_f64(ag.get(), "xi0", fa.xi0);
    out.attr_f64(ag.get(), "stress_angle", fa.stress_angle);
    out.attr_f64(ag.get(), "mean_fn", mean_fn);
    std::vector<double> lower, upper, xi, fraction, a_prime, mu;
    std::vector<std::int64_t> count;
    for (const auto& cl : fa.classes) {
      lower.push_back(cl.lower);
      upper.push_back(cl.upper);
      xi.push_back(cl.xi_mean);
      fraction.push_back(cl.fraction);
      a_prime.push_back(cl.a_prime);
      mu.push_back(cl.mu_star);
      count.push_back(cl.count);
    }
    out.f64(ag.get(), "class_lower", lower);
    out.f64(ag.get(), "class_upper", upper);
    out.f64(ag.get(), "class_xi", xi);
    out.f64(ag.get(), "class_fraction", fraction);
    out.i64(ag.get(), "class_count", count);
    out.f64(ag.get(), "a_prime", a_prime);
    out.f64(ag.get(), "mu_star", mu);
    out.f64(ag.get(), "orientation_edges", fa.orientation_edges);
    out.attr_f64(ag.get(), "network_split", fabric_settings.network_split);
    const std::pair<const char*, const analysis::FabricNetwork*> networks[] = {
        {"strong", &fa.strong}, {"weak", &fa.weak}};
    for (const auto& [name, net] : networks) {
      Id ng = out.group(ag.get(), name);
      out.attr_i64(ng.get(), "count", net->count);
      out.attr_f64(ng.get(), "a", net->a);
      out.attr_f64(ng.get(), "theta", net->theta);
      out.f64(ng.get(), "orientation", net->orientation);
    }
  }
  {
    Id rg = out.group(fg.get(), "profile");
    out.f64(rg.get(), "y", pv.centers);
    out.f64(rg.get(), "vx_mean", pv.mean);
    out.f64(rg.get(), "dx_mean", pd.mean);
    out.i64(rg.get(), "count", pv.counts);
    out.attr_f64(rg.get(), "y_min", y_lo);
    out.attr_f64(rg.get(), "y_max", y_hi);
  }

  std::printf(
      "frame %s  step %lld  mu* %.5g  k %.4g  Z %.4g  nu' %.4g  a %.4g  xi0 %.4g  alpha %.4g  "
      "beta %.4g\n",
      index_name(snap.index).c_str(), static_cast<long long>(snap.step), st.mu_star, po.k, sk.z,
      sk.nu_skeleton, fa.a, fa.xi0, alpha, beta);
  std::fflush(stdout);
}

std::string default_output(const std::string& input) {
  const fs::path p(input);
  std::string name = p.stem().string();
  name += ".analysis.h5";
  return (p.parent_path() / name).string();
}

int analyse(const AnalyseOptions& options) {
  parse_frames(options.frames);
  const std::string& path = options.input;
  if (path.empty()) throw InputError("analyse needs a run's output file (RUN.h5)");
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    std::string m = path;
    m += ": not found (expected the HDF5 output file of a talus run)";
    throw InputError(m);
  }
  QuietErrors quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    std::string m = path;
    m += ": not an HDF5 file (expected the output file of a talus run)";
    throw InputError(m);
  }
  const std::string out_path = options.output.empty() ? default_output(path) : options.output;
  if (fs::exists(out_path, ec)) {
    if (fs::equivalent(out_path, path, ec)) {
      std::string m = out_path;
      m += ": the output file is the input file";
      throw InputError(m);
    }
    if (!options.overwrite) {
      std::string m = out_path;
      m += " exists (use --overwrite to replace it)";
      throw InputError(m);
    }
  }

  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) {
    std::string m = "cannot open ";
    m += path;
    throw RuntimeError(m);
  }
  const Input in(file.get(), path);
  const Run run = read_run(in);
  const std::vector<std::size_t> chosen = select(run, options.frames, path);
  log::info(cat("analysing ", chosen.size(), " contact snapshot", chosen.size() == 1 ? "" : "s",
                " of ", path, " (", run.n, " disks, volume: ",
                run.periodic_walls ? "period x wall gap" : "bounding box of the disks", ")"));

  const std::string tmp = h5::temporary_path(out_path);
  core::create_parent_folder(out_path);
  try {
    Id of(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!of.ok()) {
      std::string m = "cannot create ";
      m += tmp;
      throw RuntimeError(m);
    }
    const Output out(tmp);
    out.attr_str(of.get(), "source", path);
    out.attr_str(of.get(), "talus_version", talus::version_string());
    out.attr_str(of.get(), "volume_method", run.periodic_walls ? "periodic_walls" : "bounding_box");
    Id frames = out.group(of.get(), "frames");
    Displacement disp(in, run);
    Warnings warned;
    for (std::size_t k : chosen)
      analyse_snapshot(in, run, run.snapshots[k], disp, out, frames.get(), warned);
    frames.close();
    if (H5Fflush(of.get(), H5F_SCOPE_GLOBAL) < 0 || !of.close()) out.fail("the data");
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  h5::commit_temporary(tmp, out_path);
  std::printf("wrote %s\n", out_path.c_str());
  std::fflush(stdout);
  return 0;
}

}  // namespace

int analyse_file(const AnalyseOptions& options) {
  try {
    return analyse(options);
  } catch (const InputError& e) {
    log::error(e.what());
    return 2;
  } catch (const std::exception& e) {
    log::error(e.what());
    return 1;
  }
}

}  // namespace talus::io
