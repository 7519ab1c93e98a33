#include "talus/h5/hdf5_file.hpp"

#include <cstdio>
#include <filesystem>

#include "talus/core/files.hpp"

namespace talus::h5 {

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

}  // namespace talus::h5
