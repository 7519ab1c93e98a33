#include "talus/h5/hdf5_file.hpp"

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "talus/core/files.hpp"

namespace talus::h5 {

namespace {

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

/// "attribute 'ATTR' of /OBJ", the name of an attribute in the by-path messages.
std::string attr_name(const std::string& obj, const char* attr) {
  return std::string("attribute '") + attr + "' of /" + obj;
}

}  // namespace

void Writer::attr_str(hid_t obj, const char* name, const std::string& value) const {
  Id type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<std::size_t>(value.size(), 1));
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  Id space(H5Screate(H5S_SCALAR), H5Sclose);
  Id a(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a.ok()) throw RuntimeError(std::string("cannot create attribute ") + name + " in " + path);
  const std::string v = value.empty() ? std::string(1, '\0') : value;
  check(H5Awrite(a.get(), type.get(), v.data()), name);
}

void Writer::attr_f64(hid_t obj, const char* name, double value) const {
  Id space(H5Screate(H5S_SCALAR), H5Sclose);
  Id a(H5Acreate2(obj, name, H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a.ok()) throw RuntimeError(std::string("cannot create attribute ") + name + " in " + path);
  check(H5Awrite(a.get(), H5T_NATIVE_DOUBLE, &value), name);
}

void Writer::attr_i64(hid_t obj, const char* name, std::int64_t value) const {
  Id space(H5Screate(H5S_SCALAR), H5Sclose);
  Id a(H5Acreate2(obj, name, H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a.ok()) throw RuntimeError(std::string("cannot create attribute ") + name + " in " + path);
  check(H5Awrite(a.get(), H5T_NATIVE_INT64, &value), name);
}

void Writer::dataset(const char* name, hid_t file_type, hid_t mem_type, std::vector<hsize_t> dims,
                     const void* data, const char* unit) const {
  Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  Id d(H5Dcreate2(file, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
       H5Dclose);
  if (!d.ok()) throw RuntimeError(std::string("cannot create dataset ") + name + " in " + path);
  if (dims[0] > 0) check(H5Dwrite(d.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), name);
  if (unit) attr_str(d.get(), "unit", unit);
}

std::string Reader::attr_str(const char* name) const {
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

double Reader::attr_f64(const char* name) const {
  if (H5Aexists(file, name) <= 0) bad(std::string("attribute '") + name + "' is missing");
  Id a(H5Aopen(file, name, H5P_DEFAULT), H5Aclose);
  double v = 0;
  if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0)
    bad(std::string("cannot read attribute ") + name);
  return v;
}

std::int64_t Reader::attr_i64(const char* name) const {
  if (H5Aexists(file, name) <= 0) bad(std::string("attribute '") + name + "' is missing");
  Id a(H5Aopen(file, name, H5P_DEFAULT), H5Aclose);
  std::int64_t v = 0;
  if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) bad(std::string("cannot read attribute ") + name);
  return v;
}

void Reader::io(const std::string& what) const {
  std::string m = "cannot read ";
  m += what;
  m += " in ";
  m += path;
  throw RuntimeError(m);
}

bool Reader::has(const std::string& name) const {
  std::size_t pos = 0;
  while (true) {
    pos = name.find('/', pos + 1);
    const std::string head = name.substr(0, pos);
    if (H5Lexists(file, head.c_str(), H5P_DEFAULT) <= 0) return false;
    if (pos == std::string::npos) return true;
  }
}

void Reader::require(const std::string& name) const {
  if (!has(name)) bad("'/" + name + "' is missing");
}

void Reader::check_format(const char* format, std::int64_t version) const {
  if (!has_attr("format") || attr_str("format") != format)
    bad(std::string("attribute 'format' is not '") + format + "'");
  const std::int64_t v = attr_i64("format_version");
  if (v != version)
    bad("format_version " + std::to_string(v) + " (this talus reads version " +
        std::to_string(version) + ")");
}

void Writer::format(const char* format, std::int64_t version) const {
  attr_str(file, "format", format);
  attr_i64(file, "format_version", version);
}

bool Reader::has_attr(const std::string& obj, const char* attr) const {
  return has(obj) && H5Aexists_by_name(file, obj.c_str(), attr, H5P_DEFAULT) > 0;
}

Id Reader::open_attr(const std::string& obj, const char* attr) const {
  if (!has_attr(obj, attr))
    bad(std::string("attribute '") + attr + "' of '/" + obj + "' is missing");
  Id a(H5Aopen_by_name(file, obj.c_str(), attr, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a.ok()) io(attr_name(obj, attr));
  return a;
}

double Reader::attr_f64(const std::string& obj, const char* attr) const {
  Id a = open_attr(obj, attr);
  double v = 0;
  if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0) io(attr_name(obj, attr));
  return v;
}

std::int64_t Reader::attr_i64(const std::string& obj, const char* attr) const {
  Id a = open_attr(obj, attr);
  std::int64_t v = 0;
  if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) io(attr_name(obj, attr));
  return v;
}

std::vector<double> Reader::attr_f64_array(const std::string& obj, const char* attr) const {
  Id a = open_attr(obj, attr);
  Id space(H5Aget_space(a.get()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (n < 0) io(attr_name(obj, attr));
  std::vector<double> v(static_cast<std::size_t>(n));
  if (n > 0 && H5Aread(a.get(), H5T_NATIVE_DOUBLE, v.data()) < 0) io(attr_name(obj, attr));
  return v;
}

std::vector<std::string> Reader::attr_strings(const std::string& obj, const char* attr) const {
  Id a = open_attr(obj, attr);
  Id type(H5Aget_type(a.get()), H5Tclose);
  Id space(H5Aget_space(a.get()), H5Sclose);
  const hid_t aid = a.get();
  return decode_strings(
      type.get(), space.get(), [aid](hid_t mem, void* buf) { return H5Aread(aid, mem, buf); },
      [&](const std::string& what) {
        bad(std::string("attribute '") + attr + "' of '/" + obj + "' " + what);
      });
}

std::string Reader::attr_str(const std::string& obj, const char* attr) const {
  const auto v = attr_strings(obj, attr);
  return v.empty() ? std::string() : v.front();
}

std::string Reader::text(const std::string& name) const {
  require(name);
  Id d(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.ok()) io("dataset /" + name);
  Id type(H5Dget_type(d.get()), H5Tclose);
  Id space(H5Dget_space(d.get()), H5Sclose);
  const hid_t did = d.get();
  const auto v = decode_strings(
      type.get(), space.get(),
      [did](hid_t mem, void* buf) { return H5Dread(did, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf); },
      [&](const std::string& what) { bad("dataset '/" + name + "' " + what); });
  return v.empty() ? std::string() : v.front();
}

std::vector<hsize_t> Reader::dims(const std::string& name) const {
  require(name);
  Id d(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.ok()) io("dataset /" + name);
  Id space(H5Dget_space(d.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) io("the dataspace of /" + name);
  std::vector<hsize_t> out(static_cast<std::size_t>(rank));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), out.data(), nullptr);
  return out;
}

void Reader::check_shape(const std::string& name, const std::vector<hsize_t>& d,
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

std::vector<double> Reader::read_row(const std::string& name, hsize_t row,
                                     const std::vector<hsize_t>& inner) const {
  const std::vector<hsize_t> d = dims(name);
  check_shape(name, d, inner);
  if (row >= d[0]) bad("'/" + name + "' has no row " + std::to_string(row));
  std::vector<hsize_t> start(d.size(), 0), count = d;
  start[0] = row;
  count[0] = 1;
  hsize_t n = 1;
  for (std::size_t k = 1; k < d.size(); ++k) n *= d[k];
  std::vector<double> out(static_cast<std::size_t>(n));
  if (n == 0) return out;
  Id ds(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) io("dataset /" + name);
  Id fspace(H5Dget_space(ds.get()), H5Sclose);
  const std::string what = "row " + std::to_string(row) + " of /" + name;
  if (H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                          nullptr) < 0)
    io(what);
  Id mspace(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (H5Dread(ds.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), H5P_DEFAULT, out.data()) < 0)
    io(what);
  return out;
}

std::vector<std::string> Reader::children(const std::string& group) const {
  require(group);
  Id g(H5Gopen2(file, group.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) bad("'/" + group + "' is not a group");
  H5G_info_t info;
  if (H5Gget_info(g.get(), &info) < 0) io("group /" + group);
  std::vector<std::string> out;
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    const ssize_t len =
        H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    if (len < 0) io("the links of /" + group);
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, k, name.data(), name.size(),
                       H5P_DEFAULT);
    name.resize(static_cast<std::size_t>(len));
    out.push_back(name);
  }
  return out;
}

std::string temporary_path(const std::string& path) {
  return core::temporary_path(path);
}

void commit_temporary(const std::string& tmp, const std::string& path) {
  core::move_into_place(tmp, path);
}

void write_file_atomically(const std::string& path,
                           const std::function<void(const Writer&)>& fill) {
  const std::string tmp = temporary_path(path);
  core::create_parent_folder(path);
  try {
    QuietErrors quiet;
    Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file.ok()) throw RuntimeError("cannot create " + tmp);
    fill(Writer{file.get(), tmp});
    if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) throw RuntimeError("cannot flush " + tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  commit_temporary(tmp, path);
}

hid_t open_for_reading(const std::string& path, const std::string& kind,
                       const std::string& missing_hint) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(kind + " " + path + " not found" + missing_hint);
  QuietErrors quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw InputError(path + ": not an HDF5 file (expected a " + kind + ")");
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw InputError("cannot open " + path);
  return f;
}

Id open_of_format(const std::string& path, const std::string& kind, const std::string& missing_hint,
                  const char* format, std::int64_t version) {
  Id file(open_for_reading(path, kind, missing_hint), H5Fclose);
  Reader{file.get(), path, format}.check_format(format, version);
  return file;
}

}  // namespace talus::h5
