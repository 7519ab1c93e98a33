#include "talus/io/checkpoint.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "talus/core/archive.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/h5/hdf5_file.hpp"

namespace talus::io {

namespace fs = std::filesystem;

namespace {

constexpr int kFormat = 1;
constexpr const char* kManifest = "manifest.txt";

/// Broadcasts rank 0's string.
std::string bcast(std::string s, MPI_Comm comm) {
  int len = static_cast<int>(s.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, comm);
  s.resize(static_cast<std::size_t>(len));
  if (len > 0) MPI_Bcast(s.data(), len, MPI_CHAR, 0, comm);
  return s;
}

/// True on every rank when `ok` holds on every rank.
bool all_of(bool ok, MPI_Comm comm) {
  int in = ok ? 1 : 0, out = 0;
  MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_MIN, comm);
  return out == 1;
}

/// FNV-1a of a whole file and its size; false when it cannot be read.
bool file_checksum(const fs::path& p, std::uint64_t& hash, std::uint64_t& bytes) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  std::vector<char> buf(1 << 20);
  hash = 0xcbf29ce484222325ull;
  bytes = 0;
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    if (n <= 0) break;
    hash = core::fnv1a(buf.data(), static_cast<std::size_t>(n), hash);
    bytes += static_cast<std::uint64_t>(n);
  }
  return !in.bad();
}

h5::Id mpio_fapl(MPI_Comm comm) {
  h5::Id fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (!fapl.ok() || H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL) < 0)
    throw RuntimeError("checkpoint: cannot select the MPI-IO driver");
  return fapl;
}

/// Collective write of a scalar int64 attribute (every rank passes the same value).
bool attr_i64(hid_t obj, const char* name, std::int64_t v) {
  h5::Id sp(H5Screate(H5S_SCALAR), H5Sclose);
  h5::Id a(H5Acreate2(obj, name, H5T_STD_I64LE, sp.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  return a.ok() && H5Awrite(a.get(), H5T_NATIVE_INT64, &v) >= 0;
}

bool read_attr_i64(hid_t obj, const char* name, std::int64_t& v) {
  if (H5Aexists(obj, name) <= 0) return false;
  h5::Id a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  return a.ok() && H5Aread(a.get(), H5T_NATIVE_INT64, &v) >= 0;
}

/// Collective write of a 1-d dataset: this rank's `n` elements at `offset` of `total`.
bool write_slice(hid_t file, const char* name, hid_t file_type, hid_t mem_type, hsize_t total,
                 hsize_t offset, hsize_t n, const void* data) {
  h5::Id space(H5Screate_simple(1, &total, nullptr), H5Sclose);
  h5::Id d(H5Dcreate2(file, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
           H5Dclose);
  if (!d.ok()) return false;
  h5::Id fs(H5Dget_space(d.get()), H5Sclose);
  h5::Id mem(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (n > 0) {
    if (H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, &offset, nullptr, &n, nullptr) < 0)
      return false;
  } else {
    H5Sselect_none(fs.get());
    H5Sselect_none(mem.get());
  }
  h5::Id dxpl(H5Pcreate(H5P_DATASET_XFER), H5Pclose);
  H5Pset_dxpl_mpio(dxpl.get(), H5FD_MPIO_COLLECTIVE);
  static const char dummy = 0;
  return H5Dwrite(d.get(), mem_type, mem.get(), fs.get(), dxpl.get(),
                  n > 0 ? data : static_cast<const void*>(&dummy)) >= 0;
}

/// Reads `n` elements at `offset` of a 1-d dataset (independently).
bool read_slice(hid_t file, const char* name, hid_t mem_type, hsize_t offset, hsize_t n, void* data,
                hsize_t* total = nullptr) {
  if (H5Lexists(file, name, H5P_DEFAULT) <= 0) return false;
  h5::Id d(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
  if (!d.ok()) return false;
  h5::Id fs(H5Dget_space(d.get()), H5Sclose);
  hsize_t dims = 0;
  if (H5Sget_simple_extent_ndims(fs.get()) != 1) return false;
  H5Sget_simple_extent_dims(fs.get(), &dims, nullptr);
  if (total) *total = dims;
  if (offset + n > dims) return false;
  if (n == 0) return true;
  h5::Id mem(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, &offset, nullptr, &n, nullptr) < 0)
    return false;
  return H5Dread(d.get(), mem_type, mem.get(), fs.get(), H5P_DEFAULT, data) >= 0;
}

/// The step of a complete checkpoint folder's name (step-<12 digits>), or -1.
std::int64_t step_of(const std::string& name) {
  if (name.size() != 17 || name.rfind("step-", 0) != 0) return -1;
  if (!std::all_of(name.begin() + 5, name.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return -1;
  return std::stoll(name.substr(5));
}

/// The steps of the complete checkpoint folders in `folder`, newest first (this process).
std::vector<std::int64_t> local_steps(const std::string& folder) {
  std::vector<std::int64_t> steps;
  std::error_code ec;
  if (fs::is_directory(folder, ec))
    for (const auto& e : fs::directory_iterator(folder, ec)) {
      const std::int64_t k = step_of(e.path().filename().string());
      if (k >= 0) steps.push_back(k);
    }
  std::sort(steps.rbegin(), steps.rend());
  return steps;
}

}  // namespace

bool Checkpoints::exist(const std::string& folder) {
  return !local_steps(folder).empty();
}

Checkpoints::Checkpoints(std::string folder, MPI_Comm comm, int keep)
    : folder_(std::move(folder)), comm_(comm), keep_(std::max(1, keep)) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

std::string Checkpoints::step_folder(std::int64_t step) const {
  std::ostringstream os;
  os << "step-" << std::setw(12) << std::setfill('0') << step;
  return (fs::path(folder_) / os.str()).string();
}

std::vector<std::int64_t> Checkpoints::list() const {
  std::vector<std::int64_t> steps;
  if (rank_ == 0) steps = local_steps(folder_);
  long long n = static_cast<long long>(steps.size());
  MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, comm_);
  steps.resize(static_cast<std::size_t>(n));
  if (n > 0) MPI_Bcast(steps.data(), static_cast<int>(n), MPI_INT64_T, 0, comm_);
  return steps;
}

std::string Checkpoints::write(std::int64_t step, const std::vector<char>& state,
                               const std::string& output_tmp) {
  const fs::path final_dir = step_folder(step);
  const fs::path tmp_dir = final_dir.string() + ".tmp";
  std::string error;
  if (rank_ == 0) {
    std::error_code ec;
    fs::remove_all(tmp_dir, ec);
    fs::create_directories(tmp_dir, ec);
    if (ec) error = "cannot create " + tmp_dir.string() + ": " + ec.message();
  }
  error = bcast(error, comm_);
  if (!error.empty()) throw RuntimeError("checkpoint: " + error);

  // Every rank's size and checksum, so that each knows its offset and rank 0 records them.
  const std::int64_t mine = static_cast<std::int64_t>(state.size());
  const std::uint64_t my_hash = core::fnv1a(state.data(), state.size());
  std::vector<std::int64_t> sizes(static_cast<std::size_t>(size_));
  std::vector<std::uint64_t> hashes(static_cast<std::size_t>(size_));
  MPI_Allgather(&mine, 1, MPI_INT64_T, sizes.data(), 1, MPI_INT64_T, comm_);
  MPI_Allgather(&my_hash, 1, MPI_UINT64_T, hashes.data(), 1, MPI_UINT64_T, comm_);
  std::vector<std::int64_t> offsets(static_cast<std::size_t>(size_) + 1, 0);
  for (int r = 0; r < size_; ++r) offsets[r + 1] = offsets[r] + sizes[r];

  const std::string state_path = (tmp_dir / "state.h5").string();
  bool ok = true;
  {
    h5::QuietErrors quiet;
    h5::Id fapl = mpio_fapl(comm_);
    h5::Id f(H5Fcreate(state_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
    if (all_of(f.ok(), comm_)) {
      ok = write_slice(f.get(), "state", H5T_NATIVE_UINT8, H5T_NATIVE_UINT8,
                       static_cast<hsize_t>(offsets.back()), static_cast<hsize_t>(offsets[rank_]),
                       static_cast<hsize_t>(mine), state.data());
      const hsize_t p = static_cast<hsize_t>(size_);
      ok = write_slice(f.get(), "offsets", H5T_STD_I64LE, H5T_NATIVE_INT64, p + 1, 0,
                       rank_ == 0 ? p + 1 : 0, offsets.data()) &&
           ok;
      ok = write_slice(f.get(), "checksums", H5T_STD_U64LE, H5T_NATIVE_UINT64, p, 0,
                       rank_ == 0 ? p : 0, hashes.data()) &&
           ok;
      {
        h5::Id root(H5Gopen2(f.get(), "/", H5P_DEFAULT), H5Gclose);
        ok = attr_i64(root.get(), "step", step) && attr_i64(root.get(), "ranks", size_) &&
             attr_i64(root.get(), "format", kFormat) && ok;
      }  // (the MPI-IO driver closes a file only once nothing in it is open)
      ok = f.close() && ok;
    } else {
      ok = false;
    }
  }
  if (!all_of(ok, comm_)) error = "cannot write " + state_path;

  if (rank_ == 0 && error.empty()) {
    std::error_code ec;
    const fs::path out_copy = tmp_dir / "output.h5";
    fs::copy_file(output_tmp, out_copy, fs::copy_options::overwrite_existing, ec);
    std::uint64_t h = 0, bytes = 0;
    if (ec)
      error = "cannot copy " + output_tmp + ": " + ec.message();
    else if (!file_checksum(out_copy, h, bytes))
      error = "cannot read back " + out_copy.string();
    if (error.empty()) {
      std::ofstream m(tmp_dir / kManifest, std::ios::trunc);
      m << "talus checkpoint " << kFormat << "\n"
        << "step " << step << "\n"
        << "ranks " << size_ << "\n"
        << "build " << talus::version_string() << "\n"
        << "output_bytes " << bytes << "\n"
        << "output_fnv1a " << h << "\n";
      m.close();
      if (!m) error = "cannot write " + (tmp_dir / kManifest).string();
    }
    if (error.empty()) {
      fs::remove_all(final_dir, ec);  // the same step checkpointed twice (a signal)
      fs::rename(tmp_dir, final_dir, ec);
      if (ec) error = "cannot rename " + tmp_dir.string() + ": " + ec.message();
    }
    if (!error.empty()) fs::remove_all(tmp_dir, ec);
  }
  error = bcast(error, comm_);
  if (!error.empty()) throw RuntimeError("checkpoint: " + error);
  // Keep the newest `keep_`.
  const std::vector<std::int64_t> steps = list();
  if (rank_ == 0)
    for (std::size_t k = static_cast<std::size_t>(keep_); k < steps.size(); ++k) {
      std::error_code ec;
      fs::remove_all(step_folder(steps[k]), ec);
    }
  return final_dir.string();
}

std::string Checkpoints::try_restore(std::int64_t step, std::vector<std::vector<char>>& states,
                                     const std::string& output_tmp) {
  const fs::path dir = step_folder(step);
  std::string reason;
  long long ranks = -1;
  if (rank_ == 0) {
    std::ifstream m(dir / kManifest);
    std::string key, build;
    long long format = -1, mstep = -1;
    unsigned long long bytes = 0, hash = 0;
    std::string word;
    if (!(m >> word >> key >> format) || word != "talus" || key != "checkpoint") {
      reason = "no readable manifest";
    } else {
      bool has_bytes = false, has_hash = false;
      while (m >> key) {
        if (key == "step")
          m >> mstep;
        else if (key == "ranks")
          m >> ranks;
        else if (key == "build")
          m >> build;
        else if (key == "output_bytes")
          has_bytes = static_cast<bool>(m >> bytes);
        else if (key == "output_fnv1a")
          has_hash = static_cast<bool>(m >> hash);
        else
          m >> word;
      }
      std::uint64_t h = 0, n = 0;
      if (format != kFormat)
        reason =
            "format " + std::to_string(format) + ", this talus reads " + std::to_string(kFormat);
      else if (mstep != step || !has_bytes || !has_hash || ranks < 1)
        reason = "an incomplete manifest";
      else if (!file_checksum(dir / "output.h5", h, n))
        reason = "its copy of the output is missing";
      else if (n != bytes || h != hash)
        reason = "its copy of the output is corrupt (checksum or size differs)";
      else if (build != talus::version_string())
        log::warning("checkpoint " + dir.string() + " was written by talus " + build +
                     ", this is " + talus::version_string() +
                     ": the continued run is not bit-identical to an uninterrupted one of either");
    }
  }
  reason = bcast(reason, comm_);
  if (!reason.empty()) return reason;
  MPI_Bcast(&ranks, 1, MPI_LONG_LONG, 0, comm_);

  // This rank's state, or (another rank count) every saved rank's.
  const bool same = ranks == size_;
  const std::size_t p = static_cast<std::size_t>(ranks);
  bool ok = true;
  {
    h5::QuietErrors quiet;
    h5::Id fapl = mpio_fapl(comm_);
    const std::string path = (dir / "state.h5").string();
    h5::Id f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
    if (!all_of(f.ok(), comm_)) return "state.h5 cannot be opened";
    std::int64_t franks = -1, fstep = -1;
    std::vector<std::int64_t> offsets(p + 1, 0);
    std::vector<std::uint64_t> hashes(p, 0);
    h5::Id root(H5Gopen2(f.get(), "/", H5P_DEFAULT), H5Gclose);
    ok = read_attr_i64(root.get(), "ranks", franks) && read_attr_i64(root.get(), "step", fstep) &&
         franks == ranks && fstep == step;
    ok = ok &&
         read_slice(f.get(), "offsets", H5T_NATIVE_INT64, 0, offsets.size(), offsets.data()) &&
         read_slice(f.get(), "checksums", H5T_NATIVE_UINT64, 0, hashes.size(), hashes.data());
    states.clear();
    for (std::size_t r = 0; ok && r < p; ++r) {
      if (same && r != static_cast<std::size_t>(rank_)) continue;
      const std::int64_t a = offsets[r], b = offsets[r + 1];
      hsize_t total = 0;
      ok = a >= 0 && b >= a;
      if (!ok) break;
      std::vector<char> s(static_cast<std::size_t>(b - a), 0);
      ok = read_slice(f.get(), "state", H5T_NATIVE_UINT8, static_cast<hsize_t>(a),
                      static_cast<hsize_t>(b - a), s.data(), &total) &&
           total == static_cast<hsize_t>(offsets.back()) &&
           core::fnv1a(s.data(), s.size()) == hashes[r];
      states.push_back(std::move(s));
    }
  }
  if (!all_of(ok, comm_)) return "state.h5 is corrupt (a rank's checksum or layout differs)";

  std::string error;
  if (rank_ == 0) {
    std::error_code ec;
    fs::copy_file(dir / "output.h5", output_tmp, fs::copy_options::overwrite_existing, ec);
    if (ec) error = "cannot copy its output to " + output_tmp + ": " + ec.message();
  }
  error = bcast(error, comm_);
  if (!error.empty()) throw RuntimeError("checkpoint " + dir.string() + ": " + error);
  saved_ranks_ = static_cast<int>(ranks);
  return "";
}

std::int64_t Checkpoints::restore(std::vector<std::vector<char>>& states,
                                  const std::string& output_tmp) {
  const std::vector<std::int64_t> steps = list();
  std::string why;
  for (std::int64_t step : steps) {
    const std::string reason = try_restore(step, states, output_tmp);
    if (reason.empty()) return step;
    const std::string msg = "checkpoint " + step_folder(step) + " is not usable: " + reason;
    log::global_warning(msg + (step == steps.back() ? "" : "; trying the one before"));
    why += (why.empty() ? "" : "; ") + msg;
  }
  if (!steps.empty()) throw RuntimeError("no usable checkpoint in " + folder_ + " (" + why + ")");
  return -1;
}

void Checkpoints::remove_all() {
  if (rank_ == 0) {
    std::error_code ec;
    fs::remove_all(folder_, ec);
  }
  MPI_Barrier(comm_);
}

}  // namespace talus::io
