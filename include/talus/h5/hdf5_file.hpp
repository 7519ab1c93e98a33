// The HDF5 layer of talus: the one owned-id type (`Id`, also used by the parallel H5MD writer
// and the checkpoints), quiet error stacks, serial typed attributes and whole datasets of the
// self-contained files (prepared samples, saved contact problems and their solutions), the one
// reader of HDF5 files (`Reader`; run files through io::RunFile), and the one write-then-rename
// of HDF5 files (`commit_temporary`): a file is written under PATH.tmp and renamed only when
// complete, so a failed write never leaves a half-written file under the final name.
#pragma once

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "talus/core/error.hpp"

namespace talus::h5 {

/// Owns an HDF5 id (the one RAII handle of talus's HDF5 code, serial and parallel): closes it
/// with the matching H5?close when destroyed, reset or moved onto. Default: no id.
class Id {
 public:
  using Closer = herr_t (*)(hid_t);
  Id() = default;
  Id(hid_t id, Closer c) : id_(id), close_(c) {}
  ~Id() { reset(); }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  Id(Id&& o) noexcept : id_(std::exchange(o.id_, -1)), close_(o.close_) {}
  Id& operator=(Id&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, -1);
      close_ = o.close_;
    }
    return *this;
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }
  /// Closes now; false when the close failed.
  bool close() {
    const herr_t s = id_ >= 0 && close_ != nullptr ? close_(id_) : 0;
    id_ = -1;
    return s >= 0;
  }
  /// Closes now, ignoring the status (error paths).
  void reset() { (void)close(); }

 private:
  hid_t id_ = -1;
  Closer close_ = nullptr;
};

/// Turns off the HDF5 error printout for the lifetime of the object.
class QuietErrors {
 public:
  QuietErrors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

/// Writes attributes and datasets into an open file; failures throw RuntimeError naming
/// the object and the file.
struct Writer {
  hid_t file;
  std::string path;
  void check(herr_t status, const std::string& what) const {
    if (status < 0) throw RuntimeError("cannot write " + what + " to " + path);
  }
  void attr_str(hid_t obj, const char* name, const std::string& value) const;
  void attr_f64(hid_t obj, const char* name, double value) const;
  void attr_i64(hid_t obj, const char* name, std::int64_t value) const;
  /// The root attributes `format` and `format_version` every talus file of one kind starts
  /// with (what Reader::check_format reads).
  void format(const char* format, std::int64_t version) const;
  /// A dataset of shape `dims` (rows first) from contiguous memory, with an optional unit.
  void dataset(const char* name, hid_t file_type, hid_t mem_type, std::vector<hsize_t> dims,
               const void* data, const char* unit) const;
  void f64(const char* name, const std::vector<double>& v, hsize_t width, const char* unit) const {
    dataset(
        name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
        width == 1 ? std::vector<hsize_t>{v.size()} : std::vector<hsize_t>{v.size() / width, width},
        v.data(), unit);
  }
  void i64(const char* name, const std::vector<std::int64_t>& v, hsize_t width) const {
    dataset(
        name, H5T_STD_I64LE, H5T_NATIVE_INT64,
        width == 1 ? std::vector<hsize_t>{v.size()} : std::vector<hsize_t>{v.size() / width, width},
        v.data(), nullptr);
  }
};

/// Reads attributes and datasets of an open file: the one reader of talus's HDF5 files
/// (prepared samples, contact problems and solutions, run files through io::RunFile). A missing
/// or malformed object throws InputError "PATH: not a valid KIND: ..."; the by-path functions
/// below throw RuntimeError "cannot read ... in PATH" when an object that exists cannot be read.
struct Reader {
  hid_t file;
  std::string path;
  std::string kind;  ///< e.g. "talus prepared sample"
  [[noreturn]] void bad(const std::string& what) const {
    throw InputError(path + ": not a valid " + kind + ": " + what);
  }
  /// RuntimeError "cannot read WHAT in PATH".
  [[noreturn]] void io(const std::string& what) const;
  /// Whether the link `name` exists (every intermediate group too).
  bool has(const std::string& name) const;
  bool has_attr(const char* name) const { return H5Aexists(file, name) > 0; }
  std::string attr_str(const char* name) const;
  double attr_f64(const char* name) const;
  std::int64_t attr_i64(const char* name) const;
  /// Reads a dataset of `width` columns (1: a 1-D dataset), flattened row by row.
  template <class T>
  std::vector<T> read(const char* name, hid_t mem_type, hsize_t width) const {
    if (!has(name)) bad(std::string("dataset '") + name + "' is missing");
    Id d(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
    Id space(H5Dget_space(d.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    hsize_t dims[2] = {0, 1};
    if (rank < 1 || rank > 2) bad(std::string("dataset '") + name + "' has the wrong shape");
    H5Sget_simple_extent_dims(space.get(), dims, nullptr);
    if ((width == 1 && rank != 1) || (width > 1 && (rank != 2 || dims[1] != width)))
      bad(std::string("dataset '") + name + "' has the wrong shape");
    std::vector<T> out(dims[0] * width);
    if (dims[0] > 0 && H5Dread(d.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
      bad(std::string("cannot read dataset ") + name);
    return out;
  }
  std::vector<double> f64(const char* name, hsize_t width) const {
    return read<double>(name, H5T_NATIVE_DOUBLE, width);
  }
  std::vector<std::int64_t> i64(const char* name, hsize_t width) const {
    return read<std::int64_t>(name, H5T_NATIVE_INT64, width);
  }

  // ---- objects named by their path from the root, attributes of any object ------------------
  /// bad("'/NAME' is missing") unless `has(name)`.
  void require(const std::string& name) const;
  /// bad() unless the root attribute `format` is `format` and `format_version` is `version`.
  void check_format(const char* format, std::int64_t version) const;
  bool has_attr(const std::string& obj, const char* attr) const;
  /// The attribute `attr` of the object `obj`; bad() when missing.
  Id open_attr(const std::string& obj, const char* attr) const;
  double attr_f64(const std::string& obj, const char* attr) const;
  std::int64_t attr_i64(const std::string& obj, const char* attr) const;
  std::vector<double> attr_f64_array(const std::string& obj, const char* attr) const;
  /// The strings of a string attribute (fixed or variable length), one per element; none for
  /// a null dataspace.
  std::vector<std::string> attr_strings(const std::string& obj, const char* attr) const;
  /// The first string of attr_strings ("" when there is none).
  std::string attr_str(const std::string& obj, const char* attr) const;
  /// A scalar string dataset (e.g. a scene text).
  std::string text(const std::string& name) const;
  /// The dimensions of a dataset.
  std::vector<hsize_t> dims(const std::string& name) const;
  /// bad() unless the dimensions `d` of `name` are [rows, inner...].
  void check_shape(const std::string& name, const std::vector<hsize_t>& d,
                   const std::vector<hsize_t>& inner) const;
  /// The whole dataset; its shape must be [rows, inner...] with the given inner dimensions.
  template <class T>
  std::vector<T> read_rows(const std::string& name, hid_t mem_type,
                           const std::vector<hsize_t>& inner = {}) const {
    const std::vector<hsize_t> d = dims(name);
    check_shape(name, d, inner);
    hsize_t count = 1;
    for (hsize_t x : d) count *= x;
    std::vector<T> out(static_cast<std::size_t>(count));
    if (count == 0) return out;
    Id ds(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok() || H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
      io("dataset /" + name);
    return out;
  }
  /// Row `row` of a dataset [rows, inner...] (doubles).
  std::vector<double> read_row(const std::string& name, hsize_t row,
                               const std::vector<hsize_t>& inner) const;
  /// Names of the links in a group, in name order.
  std::vector<std::string> children(const std::string& group) const;
};

/// A serial file's root attributes listed once for both ways: a function template
/// `header(a, s)` calls a.str / a.f64 / a.i64 / a.flag(name, s.member) for each, in the order
/// they are written; with AttrsOut it writes them, with AttrsIn it reads them into `s`.
struct AttrsOut {
  const Writer& w;
  void str(const char* name, const std::string& v) const { w.attr_str(w.file, name, v); }
  void f64(const char* name, double v) const { w.attr_f64(w.file, name, v); }
  void i64(const char* name, std::int64_t v) const { w.attr_i64(w.file, name, v); }
  void flag(const char* name, bool v) const { w.attr_i64(w.file, name, v ? 1 : 0); }
};
struct AttrsIn {
  const Reader& r;
  void str(const char* name, std::string& v) const { v = r.attr_str(name); }
  void f64(const char* name, double& v) const { v = r.attr_f64(name); }
  void i64(const char* name, std::int64_t& v) const { v = r.attr_i64(name); }
  void flag(const char* name, bool& v) const { v = r.attr_i64(name) != 0; }
};

/// The name an HDF5 file is written under until it is complete: PATH.tmp.
std::string temporary_path(const std::string& path);

/// Renames the finished, closed HDF5 file `tmp` onto `path`, replacing an existing file only
/// now: the one place a complete HDF5 file of talus is put under its final name (serial files
/// through write_file_atomically, analyses, and the parallel H5MD writer's close, on rank 0).
/// On failure removes `tmp` and throws RuntimeError "cannot rename TMP to PATH: REASON".
void commit_temporary(const std::string& tmp, const std::string& path);

/// Creates temporary_path(PATH), lets `fill` write into it, flushes, closes and commits it to
/// PATH (creating PATH's folder). On any failure the temporary file is removed and the error
/// rethrown; an existing PATH is replaced only by a complete file.
void write_file_atomically(const std::string& path, const std::function<void(const Writer&)>& fill);

/// Opens an existing HDF5 file read-only; InputError naming the file and `kind` when it is
/// missing or not HDF5. `missing_hint` is appended to the not-found message.
hid_t open_for_reading(const std::string& path, const std::string& kind,
                       const std::string& missing_hint);

/// open_for_reading, then Reader::check_format(format, version): a talus file of one kind
/// (prepared samples and slopes, contact problems and solutions), owned.
Id open_of_format(const std::string& path, const std::string& kind, const std::string& missing_hint,
                  const char* format, std::int64_t version);

}  // namespace talus::h5
