// H5MD 1.1 output through parallel HDF5 (MPI-IO driver, collective writes). See docs/output.md.
#include "talus/io/h5md_writer.hpp"

#include <hdf5.h>
#include <pwd.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>
#include <sstream>
#include <utility>

#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/files.hpp"
#include "talus/core/log.hpp"
#include "talus/h5/hdf5_file.hpp"
#include "talus/io/run_layout.hpp"

namespace talus::io {
namespace {

constexpr hsize_t kUnlimited = H5S_UNLIMITED;
constexpr std::size_t kObservableFlushRows = 256;
constexpr hsize_t kSeriesChunk = 256;
constexpr hsize_t kPairChunk = 1024;  ///< pairs per chunk of connectivity/contacts/value

using h5::Id;
namespace L = layout;

herr_t collect_error(unsigned n, const H5E_error2_t* err, void* data) {
  auto* out = static_cast<std::string*>(data);
  if (err == nullptr) return 0;
  if (n == 0 && err->desc != nullptr) *out = err->desc;  // the innermost (most specific)
  if (err->func_name != nullptr) out->append(std::string(n == 0 ? " (in " : ", ") + err->func_name);
  return 0;
}

/// The current HDF5 error stack as one line; clears it.
std::string hdf5_error_text() {
  std::string text;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, collect_error, &text);
  H5Eclear2(H5E_DEFAULT);
  if (!text.empty() && text.find(" (in ") != std::string::npos) text += ")";
  return text;
}

/// A run of consecutive global ids held by this rank.
struct Run {
  hsize_t first = 0, count = 0;
};

/// One buffered observable: a H5MD time series under observables/.
struct Series {
  std::string group;
  hid_t file_type = -1;  ///< predefined HDF5 type (not closed)
  bool integer = false;
  hsize_t width = 1;  ///< 1: value [n]; 2: value [n, 2]
  std::string unit;
  int extra = -1;  ///< index into the protocol's extra values, or -1
  std::vector<std::int64_t> ivalues;
  std::vector<double> dvalues;
};

/// One array of the XDMF companion that changes from frame to frame, read by ParaView from
/// xdmf/frames/<frame>/<name>: an HDF5 virtual dataset that maps onto the frame's row of the
/// H5MD series particles/disks/<series>/value (no copy of the data). ParaView 5.11's Xdmf3
/// readers cannot read a HyperSlab DataItem (vtkXdmf3DataSet takes the array's type before
/// reading it, and a HyperSlab has none: the geometry crashes the reader, an attribute is
/// dropped), so every DataItem of the companion names a whole dataset.
struct FrameView {
  std::string name;    ///< the view's name and the XDMF array's
  std::string series;  ///< particles/disks/<series>/value, [F, N, width]
  hsize_t width;       ///< 1: the series is [F, N]; 2: [F, N, 2]
  int column;          ///< the view is column `column` ([N]), or -1: the whole row
  std::string unit;
};
/// The views of the disks' own series (layout::kXdmfViews); a protocol's per-disk fields
/// (OutputInfo::disk_fields) follow them, each a [F, N] series of its name.
std::vector<FrameView> built_in_frame_views() {
  std::vector<FrameView> views;
  for (const L::XdmfView& v : L::kXdmfViews)
    views.push_back({v.name, v.series, static_cast<hsize_t>(v.width), v.column, v.unit});
  return views;
}

const char* shape_name(bodies::Wall::Shape s) {
  switch (s) {
    case bodies::Wall::Shape::line:
      return "line";
    case bodies::Wall::Shape::segment:
      return "segment";
    case bodies::Wall::Shape::polyline:
      return "polyline";
  }
  return "unknown";
}

}  // namespace

struct H5mdWriter::Impl {
  OutputInfo info;
  MPI_Comm comm = MPI_COMM_NULL;
  int rank = 0, size = 1;
  std::string tmp_path;
  Id file, dxpl, lcpl;
  bool closed = false;

  // particles
  std::int64_t n_total = -1;  ///< N, once known
  bool particles_created = false, static_written = false;
  std::vector<std::pair<std::int64_t, Real>> frames;  ///< (step, time) of each frame
  std::vector<FrameView> views;  ///< the frames' XDMF views: built-in, then info.disk_fields

  // contacts
  std::int64_t n_contact_frames = 0;

  // observables
  bool observables_created = false, walls_written = false;
  std::size_t n_walls = 0;
  std::vector<Series> series;
  std::string extra_group;
  std::vector<std::pair<std::string, std::string>> extra_names;  ///< (name, unit)
  std::vector<std::int64_t> obs_step;
  std::vector<double> obs_time;

  // ---- error checking -------------------------------------------------------------------
  [[noreturn]] void fail(const std::string& what) const {
    const std::string detail = hdf5_error_text();
    throw RuntimeError("HDF5 output " + tmp_path + ": " + what +
                       (detail.empty() ? std::string() : ": " + detail));
  }
  hid_t check(hid_t id, const std::string& what) const {
    if (id < 0) fail(what);
    return id;
  }
  void check_status(herr_t status, const std::string& what) const {
    if (status < 0) fail(what);
  }
  Id space(const std::vector<hsize_t>& dims, const std::vector<hsize_t>& max_dims,
           const std::string& what) const {
    return Id(check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(),
                                     max_dims.empty() ? nullptr : max_dims.data()),
                    "cannot create the dataspace of " + what),
              H5Sclose);
  }
  Id scalar_space(const std::string& what) const {
    return Id(check(H5Screate(H5S_SCALAR), "cannot create the dataspace of " + what), H5Sclose);
  }
  Id string_type(std::size_t length, const std::string& what) const {
    Id t(check(H5Tcopy(H5T_C_S1), "cannot create the string type of " + what), H5Tclose);
    check_status(H5Tset_size(t.get(), std::max<std::size_t>(length, 1)),
                 "cannot size the string type of " + what);
    check_status(H5Tset_strpad(t.get(), H5T_STR_NULLPAD), "cannot set the padding of " + what);
    check_status(H5Tset_cset(t.get(), H5T_CSET_UTF8), "cannot set the charset of " + what);
    return t;
  }

  // ---- objects --------------------------------------------------------------------------
  Id create_group(const std::string& path) const {
    return Id(check(H5Gcreate2(file.get(), path.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT),
                    "cannot create group " + path),
              H5Gclose);
  }
  Id open_group(const std::string& path) const {
    return Id(check(H5Gopen2(file.get(), path.c_str(), H5P_DEFAULT), "cannot open group " + path),
              H5Gclose);
  }
  Id open_dataset(const std::string& path) const {
    return Id(check(H5Dopen2(file.get(), path.c_str(), H5P_DEFAULT), "cannot open dataset " + path),
              H5Dclose);
  }
  /// Creates a dataset; chunked (and extensible along the first axis) when `chunk` is given.
  Id create_dataset(const std::string& path, hid_t type, const std::vector<hsize_t>& dims,
                    const std::vector<hsize_t>& max_dims, const std::vector<hsize_t>& chunk) const {
    Id sp = space(dims, max_dims, path);
    Id dcpl(check(H5Pcreate(H5P_DATASET_CREATE), "cannot create the properties of " + path),
            H5Pclose);
    if (!chunk.empty())
      check_status(H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()),
                   "cannot set the chunks of " + path);
    return Id(check(H5Dcreate2(file.get(), path.c_str(), type, sp.get(), lcpl.get(), dcpl.get(),
                               H5P_DEFAULT),
                    "cannot create dataset " + path),
              H5Dclose);
  }

  // ---- attributes (collective: every rank writes the same value) -------------------------
  void attr_raw(hid_t loc, const std::string& where, const std::string& name, hid_t file_type,
                hid_t mem_type, hid_t sp, const void* data) const {
    const std::string what = "attribute " + name + " of " + where;
    Id a(check(H5Acreate2(loc, name.c_str(), file_type, sp, H5P_DEFAULT, H5P_DEFAULT),
               "cannot create " + what),
         H5Aclose);
    check_status(H5Awrite(a.get(), mem_type, data), "cannot write " + what);
  }
  void attr_i64(hid_t loc, const std::string& where, const std::string& name,
                std::int64_t v) const {
    Id sp = scalar_space(name);
    attr_raw(loc, where, name, H5T_STD_I64LE, H5T_NATIVE_INT64, sp.get(), &v);
  }
  void attr_f64(hid_t loc, const std::string& where, const std::string& name, double v) const {
    Id sp = scalar_space(name);
    attr_raw(loc, where, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, sp.get(), &v);
  }
  void attr_i32_array(hid_t loc, const std::string& where, const std::string& name,
                      const std::vector<int>& v) const {
    Id sp = space({v.size()}, {}, name);
    attr_raw(loc, where, name, H5T_STD_I32LE, H5T_NATIVE_INT, sp.get(), v.data());
  }
  void attr_f64_array(hid_t loc, const std::string& where, const std::string& name,
                      const std::vector<double>& v) const {
    Id sp = space({v.size()}, {}, name);
    attr_raw(loc, where, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, sp.get(), v.data());
  }
  void attr_str(hid_t loc, const std::string& where, const std::string& name,
                const std::string& v) const {
    Id t = string_type(v.size(), name);
    Id sp = scalar_space(name);
    std::string padded = v;
    padded.resize(std::max<std::size_t>(v.size(), 1), '\0');
    attr_raw(loc, where, name, t.get(), t.get(), sp.get(), padded.data());
  }
  void attr_str_array(hid_t loc, const std::string& where, const std::string& name,
                      const std::vector<std::string>& v) const {
    std::size_t len = 1;
    for (const auto& s : v) len = std::max(len, s.size());
    Id t = string_type(len, name);
    if (v.empty()) {
      Id sp(check(H5Screate(H5S_NULL), "cannot create the dataspace of " + name), H5Sclose);
      Id a(check(H5Acreate2(loc, name.c_str(), t.get(), sp.get(), H5P_DEFAULT, H5P_DEFAULT),
                 "cannot create attribute " + name + " of " + where),
           H5Aclose);
      return;
    }
    std::string buf(len * v.size(), '\0');
    for (std::size_t k = 0; k < v.size(); ++k) std::copy(v[k].begin(), v[k].end(), &buf[k * len]);
    Id sp = space({v.size()}, {}, name);
    attr_raw(loc, where, name, t.get(), t.get(), sp.get(), buf.data());
  }
  /// A scalar variable-length ASCII string attribute (the units module's `unit` and
  /// `system`).
  void attr_vlstr(hid_t loc, const std::string& where, const std::string& name,
                  const std::string& v) const {
    Id t(check(H5Tcopy(H5T_C_S1), "cannot create the string type of " + name), H5Tclose);
    check_status(H5Tset_size(t.get(), H5T_VARIABLE), "cannot size the string type of " + name);
    check_status(H5Tset_cset(t.get(), H5T_CSET_ASCII), "cannot set the charset of " + name);
    Id sp = scalar_space(name);
    const char* text = v.c_str();
    attr_raw(loc, where, name, t.get(), t.get(), sp.get(), &text);
  }
  void set_unit(hid_t loc, const std::string& where, const std::string& unit) const {
    if (!unit.empty()) attr_vlstr(loc, where, L::kUnitAttribute, unit);
  }

  // ---- collective dataset writes ---------------------------------------------------------
  /// Collective write of `n_mem` elements from `buf`; `file_space` already selected.
  void write(hid_t dset, hid_t mem_type, hid_t file_space, hsize_t n_mem, const void* buf,
             const std::string& path) const {
    Id mem = space({n_mem}, {}, path);
    if (n_mem == 0) check_status(H5Sselect_none(mem.get()), "cannot select nothing in " + path);
    static const double dummy = 0;
    check_status(H5Dwrite(dset, mem_type, mem.get(), file_space, dxpl.get(),
                          n_mem == 0 ? static_cast<const void*>(&dummy) : buf),
                 "cannot write dataset " + path);
  }
  /// A small dataset created by all ranks and written by rank 0 (collectively).
  void small_dataset(const std::string& path, hid_t file_type, hid_t mem_type,
                     const std::vector<hsize_t>& dims, const void* data) const {
    Id d = create_dataset(path, file_type, dims, {}, {});
    Id fs(check(H5Dget_space(d.get()), "cannot get the dataspace of " + path), H5Sclose);
    hsize_t n = 1;
    for (hsize_t x : dims) n *= x;
    if (n == 0) return;
    if (rank != 0) check_status(H5Sselect_none(fs.get()), "cannot select nothing in " + path);
    write(d.get(), mem_type, fs.get(), rank == 0 ? n : 0, data, path);
  }
  void text_dataset(const std::string& path, const std::string& text) const {
    Id t = string_type(text.size(), path);
    Id sp = scalar_space(path);
    Id d(check(H5Dcreate2(file.get(), path.c_str(), t.get(), sp.get(), lcpl.get(), H5P_DEFAULT,
                          H5P_DEFAULT),
               "cannot create dataset " + path),
         H5Dclose);
    Id mem = scalar_space(path);
    if (rank != 0) {
      check_status(H5Sselect_none(sp.get()), "cannot select nothing in " + path);
      check_status(H5Sselect_none(mem.get()), "cannot select nothing in " + path);
    }
    std::string padded = text;
    padded.resize(std::max<std::size_t>(text.size(), 1), '\0');
    check_status(H5Dwrite(d.get(), t.get(), mem.get(), sp.get(), dxpl.get(), padded.data()),
                 "cannot write dataset " + path);
  }
  /// Extends an extensible dataset by `n_new` rows along axis 0 and writes them from rank 0.
  void append_rows(const std::string& path, hid_t mem_type, hsize_t n_new, const void* buf) const {
    Id d = open_dataset(path);
    Id fs(check(H5Dget_space(d.get()), "cannot get the dataspace of " + path), H5Sclose);
    const int nd = H5Sget_simple_extent_ndims(fs.get());
    if (nd < 1) fail("bad rank of " + path);
    std::vector<hsize_t> dims(static_cast<std::size_t>(nd));
    check_status(H5Sget_simple_extent_dims(fs.get(), dims.data(), nullptr),
                 "cannot get the dimensions of " + path);
    std::vector<hsize_t> start(dims.size(), 0), count = dims;
    start[0] = dims[0];
    count[0] = n_new;
    dims[0] += n_new;
    check_status(H5Dset_extent(d.get(), dims.data()), "cannot extend " + path);
    Id fs2(check(H5Dget_space(d.get()), "cannot get the dataspace of " + path), H5Sclose);
    hsize_t n = 1;
    for (hsize_t x : count) n *= x;
    if (rank == 0 && n > 0) {
      check_status(H5Sselect_hyperslab(fs2.get(), H5S_SELECT_SET, start.data(), nullptr,
                                       count.data(), nullptr),
                   "cannot select rows of " + path);
    } else {
      check_status(H5Sselect_none(fs2.get()), "cannot select nothing in " + path);
      n = 0;
    }
    write(d.get(), mem_type, fs2.get(), n, buf, path);
  }
  /// Selects, in `fs`, the rows of `runs` along axis `axis` (after `lead` fixed leading
  /// indices, each with count 1), all of the trailing axes.
  void select_runs(hid_t fs, const std::vector<hsize_t>& lead, const std::vector<Run>& runs,
                   const std::string& path) const {
    const int nd = H5Sget_simple_extent_ndims(fs);
    if (nd < 1) fail("bad rank of " + path);
    std::vector<hsize_t> dims(static_cast<std::size_t>(nd));
    check_status(H5Sget_simple_extent_dims(fs, dims.data(), nullptr),
                 "cannot get the dimensions of " + path);
    if (runs.empty()) {
      check_status(H5Sselect_none(fs), "cannot select nothing in " + path);
      return;
    }
    const std::size_t axis = lead.size();
    std::vector<hsize_t> start(dims.size(), 0), count = dims;
    for (std::size_t k = 0; k < axis; ++k) {
      start[k] = lead[k];
      count[k] = 1;
    }
    bool first = true;
    for (const Run& r : runs) {
      start[axis] = r.first;
      count[axis] = r.count;
      check_status(H5Sselect_hyperslab(fs, first ? H5S_SELECT_SET : H5S_SELECT_OR, start.data(),
                                       nullptr, count.data(), nullptr),
                   "cannot select the rows of " + path);
      first = false;
    }
  }
  /// Writes this rank's rows (`runs`, data in sorted-global-id order) collectively.
  /// Rows of this rank's contacts in the global (body_i, body_j) order. `bi` holds the
  /// body_i of each local row, sorted; all rows of one body_i are on this rank. Collective:
  /// a distributed exclusive prefix of the per-disk counts over the global ids, through
  /// blocks of ids (rank r handles ids [r B, (r + 1) B)), so no rank holds all counts.
  std::vector<Run> contact_runs(const std::vector<std::int64_t>& bi) const {
    int size = 1;
    MPI_Comm_size(comm, &size);
    std::int64_t n_ids = 0;  // ids are 0..N-1; N from the largest id when frames are absent
    {
      std::int64_t top = bi.empty() ? -1 : bi.back();
      MPI_Allreduce(&top, &n_ids, 1, MPI_INT64_T, MPI_MAX, comm);
      n_ids = std::max<std::int64_t>(n_ids + 1, n_total > 0 ? n_total : 0);
    }
    const std::int64_t block = std::max<std::int64_t>(1, (n_ids + size - 1) / size);
    // Per-disk groups of this rank: (id, count), in id order.
    std::vector<std::int64_t> ids, counts;
    for (std::size_t k = 0; k < bi.size(); ++k) {
      if (k == 0 || bi[k] != bi[k - 1]) {
        ids.push_back(bi[k]);
        counts.push_back(0);
      }
      ++counts.back();
    }
    // Send (id, count) to the block owners.
    std::vector<int> send_n(size, 0), recv_n(size, 0), sdisp(size, 0), rdisp(size, 0);
    for (std::int64_t id : ids) send_n[static_cast<int>(id / block)] += 2;
    std::vector<std::int64_t> sendbuf;
    sendbuf.reserve(2 * ids.size());
    for (int r = 0, o = 0; r < size; ++r) {
      sdisp[r] = o;
      o += send_n[r];
    }
    {
      std::vector<int> fill(sdisp);
      sendbuf.resize(2 * ids.size());
      for (std::size_t g = 0; g < ids.size(); ++g) {
        const int r = static_cast<int>(ids[g] / block);
        sendbuf[fill[r]++] = ids[g];
        sendbuf[fill[r]++] = counts[g];
      }
    }
    MPI_Alltoall(send_n.data(), 1, MPI_INT, recv_n.data(), 1, MPI_INT, comm);
    int n_recv = 0;
    for (int r = 0; r < size; ++r) {
      rdisp[r] = n_recv;
      n_recv += recv_n[r];
    }
    std::vector<std::int64_t> recvbuf(static_cast<std::size_t>(n_recv));
    MPI_Alltoallv(sendbuf.data(), send_n.data(), sdisp.data(), MPI_INT64_T, recvbuf.data(),
                  recv_n.data(), rdisp.data(), MPI_INT64_T, comm);
    // Block owner: exclusive prefix within the block, then across blocks.
    int me = 0;
    MPI_Comm_rank(comm, &me);
    const std::int64_t first = me * block;
    const std::int64_t width = std::max<std::int64_t>(0, std::min(block, n_ids - first));
    std::vector<std::int64_t> prefix(static_cast<std::size_t>(width) + 1, 0);
    for (int a = 0; a + 1 < n_recv; a += 2) prefix[recvbuf[a] - first + 1] += recvbuf[a + 1];
    for (std::size_t k = 1; k < prefix.size(); ++k) prefix[k] += prefix[k - 1];
    std::int64_t block_total = prefix.back(), block_offset = 0;
    MPI_Exscan(&block_total, &block_offset, 1, MPI_INT64_T, MPI_SUM, comm);
    if (me == 0) block_offset = 0;
    std::vector<std::int64_t> replies(static_cast<std::size_t>(n_recv));
    for (int a = 0; a + 1 < n_recv; a += 2) {
      replies[a] = recvbuf[a];
      replies[a + 1] = block_offset + prefix[recvbuf[a] - first];
    }
    std::vector<std::int64_t> answers(sendbuf.size());
    MPI_Alltoallv(replies.data(), recv_n.data(), rdisp.data(), MPI_INT64_T, answers.data(),
                  send_n.data(), sdisp.data(), MPI_INT64_T, comm);
    // Answers come back in the order sent: map id -> offset.
    std::vector<std::pair<std::int64_t, std::int64_t>> offset_of;
    offset_of.reserve(ids.size());
    for (std::size_t a = 0; a + 1 < answers.size(); a += 2)
      offset_of.emplace_back(answers[a], answers[a + 1]);
    std::sort(offset_of.begin(), offset_of.end());
    std::vector<Run> runs;
    for (std::size_t g = 0; g < ids.size(); ++g) {
      const hsize_t start = static_cast<hsize_t>(offset_of[g].second);
      const hsize_t count = static_cast<hsize_t>(counts[g]);
      if (!runs.empty() && runs.back().first + runs.back().count == start)
        runs.back().count += count;
      else
        runs.push_back(Run{start, count});
    }
    return runs;
  }

  void write_runs(const std::string& path, hid_t mem_type, const std::vector<hsize_t>& lead,
                  const std::vector<Run>& runs, hsize_t n_mem, const void* buf) const {
    Id d = open_dataset(path);
    Id fs(check(H5Dget_space(d.get()), "cannot get the dataspace of " + path), H5Sclose);
    select_runs(fs.get(), lead, runs, path);
    write(d.get(), mem_type, fs.get(), runs.empty() ? 0 : n_mem, buf, path);
  }

  // ---- collective helpers ----------------------------------------------------------------
  /// Global sum of `local`; throws on every rank when any rank reports `bad`.
  std::int64_t global_sum(std::int64_t local, bool bad, const std::string& what) const {
    std::int64_t in[2] = {local, bad ? 1 : 0}, out[2] = {0, 0};
    MPI_Allreduce(in, out, 2, MPI_INT64_T, MPI_SUM, comm);
    if (out[1] > 0) throw RuntimeError("HDF5 output " + tmp_path + ": " + what);
    return out[0];
  }

  /// Local owned disks sorted by global id, and their runs; checks ids against N.
  std::vector<Index> sorted_owned(const bodies::DiskStore& disks, std::vector<Run>& runs,
                                  const char* caller) {
    const Index n = disks.n_local();
    std::vector<Index> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), Index{0});
    const auto& gid = disks.global_id();
    std::sort(order.begin(), order.end(), [&](Index a, Index b) { return gid[a] < gid[b]; });
    const std::int64_t total = global_sum(n, false, "");
    bool bad = n_total >= 0 && total != n_total;
    runs.clear();
    for (std::size_t k = 0; k < order.size(); ++k) {
      const GlobalId g = gid[order[k]];
      if (g < 0 || g >= total || (k > 0 && g == gid[order[k - 1]])) bad = true;
      if (!runs.empty() && runs.back().first + runs.back().count == static_cast<hsize_t>(g))
        ++runs.back().count;
      else
        runs.push_back({static_cast<hsize_t>(g), 1});
    }
    global_sum(0, bad,
               std::string(caller) +
                   ": the owned disks' global ids must be unique, in [0, N) with N the total "
                   "number of disks, and N must not change over the run");
    n_total = total;
    return order;
  }

  // ---- layout ----------------------------------------------------------------------------
  /// The author: TALUS_AUTHOR, else the account's full name (the passwd GECOS field up to its
  /// first comma), else its login name, else USER or LOGNAME, else "unknown"; the email from
  /// TALUS_AUTHOR_EMAIL (none when unset). Rank 0's, on every rank: the attributes are written
  /// collectively, with one value.
  std::pair<std::string, std::string> run_author() const {
    std::string name, email;
    if (rank == 0) {
      if (const char* e = std::getenv("TALUS_AUTHOR"); e && *e) name = e;
      if (name.empty())
        if (const passwd* pw = getpwuid(getuid())) {
          if (pw->pw_gecos)
            name = std::string(pw->pw_gecos).substr(0, std::string(pw->pw_gecos).find(','));
          if (name.empty() && pw->pw_name) name = pw->pw_name;
        }
      for (const char* v : {"USER", "LOGNAME"})
        if (const char* e = std::getenv(v); name.empty() && e && *e) name = e;
      if (name.empty()) name = "unknown";
      if (const char* e = std::getenv("TALUS_AUTHOR_EMAIL"); e && *e) email = e;
    }
    for (std::string* s : {&name, &email}) {
      unsigned long n = s->size();
      MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG, 0, comm);
      s->resize(n);
      if (n > 0) MPI_Bcast(s->data(), static_cast<int>(n), MPI_CHAR, 0, comm);
    }
    return {name, email};
  }

  void create_metadata() {
    {
      Id g = create_group(L::kH5md);
      const std::string where = std::string("/") + L::kH5md;
      attr_i32_array(g.get(), where, L::kH5mdVersionAttribute,
                     {L::kH5mdVersion[0], L::kH5mdVersion[1]});
      // H5MD's author is the person who ran it (creator: the program).
      Id a = create_group(L::kAuthor);
      const std::string author_where = std::string("/") + L::kAuthor;
      const auto [author, email] = run_author();
      attr_str(a.get(), author_where, L::kNameAttribute, author);
      if (!email.empty()) attr_str(a.get(), author_where, L::kEmailAttribute, email);
      Id c = create_group(L::kCreator);
      const std::string creator_where = std::string("/") + L::kCreator;
      attr_str(c.get(), creator_where, L::kNameAttribute, L::kCreatorName);
      attr_str(c.get(), creator_where, L::kVersionAttribute, talus::version_string());
      // The units module: every dimensionful dataset has its `unit` (set_unit).
      Id u = create_group(L::kUnitsModule);
      const std::string units_where = std::string("/") + L::kUnitsModule;
      attr_i32_array(u.get(), units_where, L::kVersionAttribute,
                     {L::kUnitsModuleVersion[0], L::kUnitsModuleVersion[1]});
      attr_vlstr(u.get(), units_where, L::kSystemAttribute, L::kUnitSystem);
    }
    {
      Id box = create_group(L::kBox);
      const std::string where = std::string("/") + L::kBox;
      Id sp = scalar_space(L::kDimensionAttribute);
      const int dim = L::kDimension;
      attr_raw(box.get(), where, L::kDimensionAttribute, H5T_STD_I32LE, H5T_NATIVE_INT, sp.get(),
               &dim);
      attr_str_array(box.get(), where, L::kBoundaryAttribute,
                     {info.periodic_x ? L::kPeriodic : L::kNonPeriodic, L::kNonPeriodic});
      if (info.periodic_x) {
        const double edges[2] = {info.x_max - info.x_min, 0.0};
        small_dataset(L::kBoxEdges, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {2}, edges);
        attr_f64_array(box.get(), where, L::kXRangeAttribute, {info.x_min, info.x_max});
      }
    }
    {
      Id p = create_group(L::kParameters);
      const std::string where = std::string("/") + L::kParameters;
      text_dataset(L::kScene, info.scene_text);
      attr_str(p.get(), where, L::kSceneFileAttribute, info.scene_file);
      attr_str(p.get(), where, L::kCommandLineAttribute, info.command_line);
      attr_str(p.get(), where, L::kKernelAttribute, info.kernel);
      attr_f64(p.get(), where, L::kDtAttribute, info.dt);
      attr_str_array(p.get(), where, L::kMaterialsAttribute, info.material_names);
      attr_str_array(p.get(), where, L::kWallNamesAttribute, info.wall_names);
      Id b = create_group(L::kBuild);
      const std::string build_where = std::string("/") + L::kBuild;
      attr_str(b.get(), build_where, L::kVersionAttribute, talus::version());
      attr_str(b.get(), build_where, L::kGitHashAttribute, talus::git_hash());
      attr_str(b.get(), build_where, L::kBuildTypeAttribute, talus::build_type());
      attr_str(b.get(), build_where, L::kCompilerAttribute, talus::compiler());
      attr_i64(b.get(), build_where, L::kHavePetscAttribute, talus::have_petsc() ? 1 : 0);
    }
    {
      Id c = create_group(L::kContactFrames);
      Id o = create_group(L::kObservables);
    }
  }

  /// A H5MD time series group: step, time and an extensible value [0, inner...].
  void create_series(const std::string& group, hid_t value_type, const std::vector<hsize_t>& inner,
                     hsize_t chunk_rows, const std::string& unit, const std::string& link_to) {
    Id g = create_group(group);
    const std::string step = group + "/" + L::kStep, time = group + "/" + L::kTime;
    if (link_to.empty()) {
      Id s = create_dataset(step, H5T_STD_I64LE, {0}, {kUnlimited}, {kSeriesChunk});
      Id t = create_dataset(time, H5T_IEEE_F64LE, {0}, {kUnlimited}, {kSeriesChunk});
      set_unit(t.get(), "/" + time, L::unit::kSecond);
    } else {
      for (const char* part : {L::kStep, L::kTime}) {
        const std::string from = link_to + "/" + part, to = group + "/" + part;
        check_status(H5Lcreate_hard(file.get(), from.c_str(), file.get(), to.c_str(), lcpl.get(),
                                    H5P_DEFAULT),
                     "cannot link " + to + " to " + from);
      }
    }
    std::vector<hsize_t> dims{0}, max_dims{kUnlimited}, chunk{chunk_rows};
    for (hsize_t x : inner) {
      dims.push_back(x);
      max_dims.push_back(x == 0 ? kUnlimited : x);
      chunk.push_back(std::max<hsize_t>(x, 1));
    }
    const std::string value = group + "/" + L::kValue;
    Id v = create_dataset(value, value_type, dims, max_dims, chunk);
    set_unit(v.get(), "/" + value, unit);
  }

  /// connectivity/contacts, the disk-disk contacts of the snapshots as a time-dependent list
  /// of pairs (H5MD 1.1): step, time, value [0, 0, 2] with the fill value for the rows past a
  /// snapshot's pairs, particles_group referring to particles/disks. Collective.
  void create_contact_pairs() const {
    const std::string g = L::kContactPairs;
    Id grp = create_group(g);
    const std::string step = g + "/" + L::kStep, time = g + "/" + L::kTime,
                      value = g + "/" + L::kValue;
    create_dataset(step, H5T_STD_I64LE, {0}, {kUnlimited}, {kSeriesChunk});
    {
      Id t = create_dataset(time, H5T_IEEE_F64LE, {0}, {kUnlimited}, {kSeriesChunk});
      set_unit(t.get(), "/" + time, L::unit::kSecond);
    }
    Id sp = space({0, 0, 2}, {kUnlimited, kUnlimited, 2}, value);
    Id dcpl(check(H5Pcreate(H5P_DATASET_CREATE), "cannot create the properties of " + value),
            H5Pclose);
    const hsize_t chunk[3] = {1, kPairChunk, 2};
    check_status(H5Pset_chunk(dcpl.get(), 3, chunk), "cannot set the chunks of " + value);
    const std::int64_t fill = L::kPairFill;
    check_status(H5Pset_fill_value(dcpl.get(), H5T_NATIVE_INT64, &fill),
                 "cannot set the fill value of " + value);
    Id v(check(H5Dcreate2(file.get(), value.c_str(), H5T_STD_I64LE, sp.get(), lcpl.get(),
                          dcpl.get(), H5P_DEFAULT),
               "cannot create dataset " + value),
         H5Dclose);
    hobj_ref_t ref;
    check_status(
        H5Rcreate(&ref, file.get(), (std::string("/") + L::kDisks).c_str(), H5R_OBJECT, -1),
        "cannot refer to /" + std::string(L::kDisks));
    Id rs = scalar_space(L::kParticlesGroupAttribute);
    attr_raw(grp.get(), "/" + g, L::kParticlesGroupAttribute, H5T_STD_REF_OBJ, H5T_STD_REF_OBJ,
             rs.get(), &ref);
  }

  /// Row n_contact_frames of connectivity/contacts: the disk-disk contacts among this rank's
  /// rows `bi`, `bj` (global order, walls as bj < 0) at (step, time). Collective.
  void write_contact_pairs(std::int64_t step, Real time, const std::vector<std::int64_t>& bi,
                           const std::vector<std::int64_t>& bj) {
    if (n_contact_frames == 0) create_contact_pairs();
    std::vector<std::int64_t> pair_i, pairs;
    for (std::size_t k = 0; k < bi.size(); ++k)
      if (bj[k] >= 0) {
        pair_i.push_back(bi[k]);
        pairs.push_back(bi[k]);
        pairs.push_back(bj[k]);
      }
    std::int64_t local = static_cast<std::int64_t>(pair_i.size()), total = 0;
    MPI_Allreduce(&local, &total, 1, MPI_INT64_T, MPI_SUM, comm);
    const std::vector<Run> runs = contact_runs(pair_i);
    const std::string g = L::kContactPairs;
    append_rows(g + "/" + L::kStep, H5T_NATIVE_INT64, 1, &step);
    const double t = time;
    append_rows(g + "/" + L::kTime, H5T_NATIVE_DOUBLE, 1, &t);
    const std::string value = g + "/" + L::kValue;
    const auto row = static_cast<hsize_t>(n_contact_frames);
    {
      Id d = open_dataset(value);
      Id fs(check(H5Dget_space(d.get()), "cannot get the dataspace of " + value), H5Sclose);
      hsize_t dims[3] = {0, 0, 2};
      check_status(H5Sget_simple_extent_dims(fs.get(), dims, nullptr) == 3 ? 0 : -1,
                   "cannot get the dimensions of " + value);
      dims[0] = row + 1;
      dims[1] = std::max<hsize_t>(dims[1], static_cast<hsize_t>(total));
      check_status(H5Dset_extent(d.get(), dims), "cannot extend " + value);
    }
    if (total > 0) write_runs(value, H5T_NATIVE_INT64, {row}, runs, pairs.size(), pairs.data());
  }

  /// The XDMF views of frame `f` (`views`), once its rows are written. Collective.
  void create_frame_views(hsize_t f) const {
    const hsize_t n = static_cast<hsize_t>(n_total);
    const auto frame = static_cast<std::int64_t>(f);
    Id g = create_group(L::xdmf_frame(frame));
    for (const FrameView& v : views) {
      const std::string path = L::xdmf_view(frame, v.name);
      const std::string source = "/" + L::disk_series(v.series, L::kValue);
      const bool whole_row = v.column < 0;
      Id view_space = v.width == 2 && whole_row ? space({n, 2}, {}, path) : space({n}, {}, path);
      std::vector<hsize_t> source_dims{f + 1, n}, start{f, 0}, count{1, n};
      if (v.width == 2) {
        source_dims.push_back(2);
        start.push_back(whole_row ? 0 : static_cast<hsize_t>(v.column));
        count.push_back(whole_row ? 2 : 1);
      }
      Id source_space = space(source_dims, {}, source);
      check_status(H5Sselect_hyperslab(source_space.get(), H5S_SELECT_SET, start.data(), nullptr,
                                       count.data(), nullptr),
                   "cannot select frame " + std::to_string(f) + " of " + source);
      Id dcpl(check(H5Pcreate(H5P_DATASET_CREATE), "cannot create the properties of " + path),
              H5Pclose);
      check_status(
          H5Pset_virtual(dcpl.get(), view_space.get(), ".", source.c_str(), source_space.get()),
          "cannot map " + path + " onto " + source);
      Id d(check(H5Dcreate2(file.get(), path.c_str(), H5T_IEEE_F64LE, view_space.get(), lcpl.get(),
                            dcpl.get(), H5P_DEFAULT),
                 "cannot create dataset " + path),
           H5Dclose);
      set_unit(d.get(), "/" + path, v.unit);
    }
  }

  void create_particles() {
    const hsize_t n = static_cast<hsize_t>(n_total);
    const std::string position = L::disk(L::kPosition);
    create_series(position, H5T_IEEE_F64LE, {n, 2}, 1, L::unit::kMetre, "");
    create_series(L::disk(L::kVelocity), H5T_IEEE_F64LE, {n, 2}, 1, L::unit::kMetrePerSecond,
                  position);
    create_series(L::disk(L::kAngle), H5T_IEEE_F64LE, {n}, 1, L::unit::kRadian, position);
    create_series(L::disk(L::kOmega), H5T_IEEE_F64LE, {n}, 1, L::unit::kRadianPerSecond, position);
    for (const auto& [name, unit] : info.disk_fields)
      create_series(L::disk(name), H5T_IEEE_F64LE, {n}, 1, unit, position);
    particles_created = true;
  }

  /// A series of observables, its group `group` (observables/...).
  void add_series(const std::string& group, hid_t type, bool integer, hsize_t width,
                  const std::string& unit) {
    Series s;
    s.group = group;
    s.file_type = type;
    s.integer = integer;
    s.width = width;
    s.unit = unit;
    series.push_back(std::move(s));
  }

  void create_observables(const std::vector<bodies::Wall>& walls) {
    define_series(walls);
    const std::string first = series.front().group;
    for (const Series& s : series) {
      std::vector<hsize_t> inner;
      if (s.width > 1) inner.push_back(s.width);
      create_series(s.group, s.file_type, inner, kSeriesChunk, s.unit,
                    &s == &series.front() ? std::string() : first);
    }
    n_walls = walls.size();
    observables_created = true;
  }

  /// The observables' series (names, types, widths), in the order of append_observables.
  void define_series(const std::vector<bodies::Wall>& walls) {
    series.clear();
    for (const L::RunObservable& o : L::kRunObservables) {
      switch (o.type) {
        case L::ValueType::int64:
          add_series(L::observable(o.name), H5T_STD_I64LE, true, 1, o.unit);
          break;
        case L::ValueType::uint8:
          add_series(L::observable(o.name), H5T_STD_U8LE, true, 1, o.unit);
          break;
        case L::ValueType::float64:
          add_series(L::observable(o.name), H5T_IEEE_F64LE, false, 1, o.unit);
          break;
      }
    }
    for (std::size_t k = 0; k < walls.size(); ++k) {
      const std::string name = wall_name(walls, k);
      add_series(L::wall_observable(name, L::kWallPosition), H5T_IEEE_F64LE, false, 2,
                 L::unit::kMetre);
      add_series(L::wall_observable(name, L::kWallForce), H5T_IEEE_F64LE, false, 2,
                 L::unit::kForce);
    }
    for (std::size_t k = 0; k < extra_names.size(); ++k) {
      add_series(L::observable(extra_group + "/" + extra_names[k].first), H5T_IEEE_F64LE, false, 1,
                 extra_names[k].second);
      series.back().extra = static_cast<int>(k);
    }
  }

  /// The bookkeeping of what the file holds (saved by a checkpoint, loaded on resume).
  void bookkeeping(core::Archive& ar) {
    ar.tag("output");
    ar(n_total, particles_created, static_written, n_contact_frames, observables_created,
       walls_written, extra_group);
    std::uint64_t nw = n_walls;
    ar(nw);
    n_walls = static_cast<std::size_t>(nw);
    std::vector<std::int64_t> frame_step;
    std::vector<double> frame_time;
    std::vector<std::string> names, units;
    for (const auto& [k, t] : frames) {
      frame_step.push_back(k);
      frame_time.push_back(t);
    }
    for (const auto& [n, u] : extra_names) {
      names.push_back(n);
      units.push_back(u);
    }
    ar(frame_step, frame_time, names, units);
    if (ar.loading()) {
      if (frame_step.size() != frame_time.size() || names.size() != units.size())
        throw RuntimeError("checkpoint: inconsistent output bookkeeping");
      frames.clear();
      for (std::size_t k = 0; k < frame_step.size(); ++k)
        frames.emplace_back(frame_step[k], frame_time[k]);
      extra_names.clear();
      for (std::size_t k = 0; k < names.size(); ++k) extra_names.emplace_back(names[k], units[k]);
    }
    // The series of the observables: names and layout (the HDF5 types only serve creation).
    std::uint64_t ns = series.size();
    ar(ns);
    ar.expect(ns);
    if (ar.loading()) series.assign(static_cast<std::size_t>(ns), Series{});
    for (Series& x : series) ar(x.group, x.integer, x.width, x.unit, x.extra);
  }

  std::string wall_name(const std::vector<bodies::Wall>& walls, std::size_t k) const {
    std::string name = walls[k].name();
    if (name.empty() && k < info.wall_names.size()) name = info.wall_names[k];
    if (name.empty()) name = "wall_" + std::to_string(k);
    std::replace(name.begin(), name.end(), '/', '_');
    return name;
  }

  void write_wall_geometry(const std::vector<bodies::Wall>& walls) {
    for (std::size_t k = 0; k < walls.size(); ++k) {
      const bodies::Wall& w = walls[k];
      const std::string path = L::wall_geometry(wall_name(walls, k));
      Id g = create_group(path);
      attr_str(g.get(), "/" + path, L::kShapeAttribute, shape_name(w.shape()));
      attr_i64(g.get(), "/" + path, L::kWallMaterialAttribute, w.material());
      std::vector<double> pts;
      const Vec2 d = w.displacement();
      if (w.shape() == bodies::Wall::Shape::line) {
        const Vec2 p = w.line_point() - d;
        pts = {p.x(), p.y()};
        attr_f64_array(g.get(), "/" + path, L::kNormalAttribute,
                       {w.line_normal().x(), w.line_normal().y()});
      } else {
        const Vec2 a = w.segment(0).a - d;
        pts = {a.x(), a.y()};
        for (int s = 0; s < w.n_segments(); ++s) {
          const Vec2 b = w.segment(s).b - d;
          pts.push_back(b.x());
          pts.push_back(b.y());
        }
      }
      small_dataset(path + "/" + L::kWallPoints, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                    {pts.size() / 2, 2}, pts.data());
    }
    walls_written = true;
  }

  void flush_observables() {
    if (obs_step.empty() || !observables_created) return;
    const hsize_t n = obs_step.size();
    const std::string first = series.front().group;
    append_rows(first + "/" + L::kStep, H5T_NATIVE_INT64, n, obs_step.data());
    append_rows(first + "/" + L::kTime, H5T_NATIVE_DOUBLE, n, obs_time.data());
    for (Series& s : series) {
      const std::string value = s.group + "/" + L::kValue;
      if (s.integer)
        append_rows(value, H5T_NATIVE_INT64, n, s.ivalues.data());
      else
        append_rows(value, H5T_NATIVE_DOUBLE, n, s.dvalues.data());
      s.ivalues.clear();
      s.dvalues.clear();
    }
    obs_step.clear();
    obs_time.clear();
  }

  // ---- XDMF ------------------------------------------------------------------------------
  std::string xdmf_path() const {
    const std::string& p = info.path;
    if (p.size() > 3 && p.compare(p.size() - 3, 3, ".h5") == 0)
      return p.substr(0, p.size() - 3) + ".xdmf";
    return p + ".xdmf";
  }

  /// Writes the XDMF companion as "<xdmf_path()>.tmp" (close() renames it into place).
  void write_xdmf() const {
    const std::string h5 = [&] {
      const auto slash = info.path.find_last_of('/');
      return slash == std::string::npos ? info.path : info.path.substr(slash + 1);
    }();
    const std::int64_t nf = static_cast<std::int64_t>(frames.size());
    const std::int64_t n = n_total;
    std::ostringstream x;
    x.precision(17);
    x << "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
      << "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
      << "<Xdmf xmlns:xi=\"http://www.w3.org/2001/XInclude\" Version=\"3.0\">\n"
      << "  <Domain>\n"
      << "    <Grid Name=\"disks\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    const auto hdf = [&](const std::string& dims, const char* number_type, int precision,
                         const std::string& dataset) {
      std::ostringstream s;
      s << "<DataItem Dimensions=\"" << dims << "\" NumberType=\"" << number_type
        << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << h5 << ":" << dataset
        << "</DataItem>";
      return s.str();
    };
    const auto disk = [](const char* name) { return "/" + L::disk(name); };
    const std::string geometry = views.front().name;  // the positions (layout::kXdmfViews)
    const std::string ns = std::to_string(n);
    for (std::int64_t f = 0; f < nf; ++f) {
      x << "      <Grid Name=\"" << L::xdmf_grid_name(f) << "\" GridType=\"Uniform\">\n"
        << "        <Time Value=\"" << frames[static_cast<std::size_t>(f)].second << "\"/>\n"
        << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n
        << "\" NodesPerElement=\"1\">\n"
        << "          " << hdf(ns, "Int", 8, disk(L::kId)) << "\n"
        << "        </Topology>\n"
        << "        <Geometry GeometryType=\"XY\">\n"
        << "          " << hdf(ns + " 2", "Float", 8, "/" + L::xdmf_view(f, geometry)) << "\n"
        << "        </Geometry>\n"
        << "        <Attribute Name=\"" << L::kRadius
        << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << "          " << hdf(ns, "Float", 8, disk(L::kRadius)) << "\n"
        << "        </Attribute>\n"
        << "        <Attribute Name=\"" << L::kMaterial
        << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << "          " << hdf(ns, "Int", 4, disk(L::kMaterial)) << "\n"
        << "        </Attribute>\n";
      for (const FrameView& v : views) {
        if (v.name == geometry) continue;
        std::string view = "/";
        view += L::xdmf_view(f, v.name);
        x << "        <Attribute Name=\"" << v.name
          << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
          << "          " << hdf(ns, "Float", 8, view) << "\n"
          << "        </Attribute>\n";
      }
      x << "      </Grid>\n";
    }
    x << "    </Grid>\n  </Domain>\n</Xdmf>\n";
    const std::string out = xdmf_path() + ".tmp";
    std::ofstream os(out, std::ios::trunc);
    os << x.str();
    os.close();
    if (!os) {
      std::remove(out.c_str());
      throw RuntimeError("cannot write the XDMF file " + out);
    }
  }
};

// ---- public interface --------------------------------------------------------------------

H5mdWriter::H5mdWriter(const OutputInfo& info, MPI_Comm comm) : impl_(std::make_unique<Impl>()) {
  open(info, comm, nullptr);
}

H5mdWriter::H5mdWriter(const OutputInfo& info, MPI_Comm comm, core::Archive& state)
    : impl_(std::make_unique<Impl>()) {
  open(info, comm, &state);
}

void H5mdWriter::open(const OutputInfo& info, MPI_Comm comm, core::Archive* resume) {
  Impl& m = *impl_;
  m.info = info;
  m.views = built_in_frame_views();
  for (const auto& [name, unit] : info.disk_fields) {
    bool ok = !name.empty() &&
              name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") == std::string::npos;
    // The disks' own names, and those of H5MD's particle elements talus does not write.
    for (const char* taken : {L::kPosition, L::kVelocity, L::kAngle, L::kOmega, L::kRadius,
                              L::kMaterial, L::kId, "box", "vx", "vy", "species", "image"})
      ok = ok && name != taken;
    for (const FrameView& v : m.views) ok = ok && v.name != name;
    TALUS_REQUIRE(ok, "per-disk field '" + name +
                          "': needs a new lower-case name (letters, digits, _) for "
                          "particles/disks/<name>");
    m.views.push_back({name, name, 1, -1, unit});
  }
  m.tmp_path = h5::temporary_path(info.path);
  MPI_Comm_dup(comm, &m.comm);
  MPI_Comm_rank(m.comm, &m.rank);
  MPI_Comm_size(m.comm, &m.size);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (resume) {
    try {
      m.bookkeeping(*resume);
    } catch (...) {
      MPI_Comm_free(&m.comm);
      impl_.reset();
      throw;
    }
  }

  Id fapl(m.check(H5Pcreate(H5P_FILE_ACCESS), "cannot create the file access properties"),
          H5Pclose);
  m.check_status(H5Pset_fapl_mpio(fapl.get(), m.comm, MPI_INFO_NULL),
                 "cannot select the MPI-IO driver");
  m.check_status(H5Pset_coll_metadata_write(fapl.get(), true),
                 "cannot select collective metadata writes");
  // A new run creates the file; a resumed one reopens the checkpoint's copy of it.
  const hid_t f = resume ? H5Fopen(m.tmp_path.c_str(), H5F_ACC_RDWR, fapl.get())
                         : H5Fcreate(m.tmp_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get());
  // Collective agreement: either every rank has the file or every rank throws.
  int ok = f >= 0 ? 1 : 0, all_ok = 0;
  MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, m.comm);
  if (f >= 0) m.file = Id(f, H5Fclose);
  if (!all_ok) {
    m.file.reset();
    const std::string detail = hdf5_error_text();
    MPI_Comm_free(&m.comm);
    const std::string path = m.tmp_path;
    impl_.reset();
    throw RuntimeError(
        "HDF5 output " + path +
        (resume ? ": cannot reopen the checkpoint's copy" : ": cannot create the file") +
        (detail.empty() ? std::string() : ": " + detail));
  }
  try {
    m.dxpl =
        Id(m.check(H5Pcreate(H5P_DATASET_XFER), "cannot create the transfer properties"), H5Pclose);
    m.check_status(H5Pset_dxpl_mpio(m.dxpl.get(), H5FD_MPIO_COLLECTIVE),
                   "cannot select collective transfers");
    m.lcpl = Id(m.check(H5Pcreate(H5P_LINK_CREATE), "cannot create the link properties"), H5Pclose);
    m.check_status(H5Pset_create_intermediate_group(m.lcpl.get(), 1),
                   "cannot set intermediate group creation");
    if (!resume) m.create_metadata();
  } catch (...) {
    m.dxpl.reset();
    m.lcpl.reset();
    m.file.reset();
    if (!resume) std::remove(m.tmp_path.c_str());  // a resumed copy stays for the next attempt
    MPI_Comm_free(&m.comm);
    impl_.reset();
    throw;
  }
}

void H5mdWriter::checkpoint(core::Archive& state) {
  Impl& m = *impl_;
  TALUS_REQUIRE(!m.closed, "checkpoint after close");
  TALUS_REQUIRE(!state.loading(), "H5mdWriter::checkpoint saves; the resume constructor loads");
  m.flush_observables();
  m.check_status(H5Fflush(m.file.get(), H5F_SCOPE_GLOBAL), "cannot flush the file");
  m.bookkeeping(state);
}

std::string H5mdWriter::temporary_path() const {
  return impl_->tmp_path;
}

bool H5mdWriter::discard() {
  if (!impl_) return true;
  Impl& m = *impl_;
  if (m.closed) return true;
  // An error path: drop the half-written file; the final path is never touched. Its space is
  // given back first (truncated to nothing): closing a file writes what HDF5's caches still
  // hold, and on a full disk that write fails; HDF5 (1.10) then keeps the file's id
  // half-closed, and its own clean-up at MPI_Finalize crashes on it (SIGSEGV in
  // H5F__close_cb, exit 139, after the run's message). Truncated, the close's writes fit
  // unless the disk has no room even for them.
  m.dxpl.reset();
  m.lcpl.reset();
  bool closed = true;
  if (m.file.ok()) {
    std::error_code ec;
    std::filesystem::resize_file(m.tmp_path, 0, ec);  // the file is removed below anyway
    closed = m.file.close();
  }
  H5Eclear2(H5E_DEFAULT);
  std::remove(m.tmp_path.c_str());
  m.closed = true;
  return closed;
}

H5mdWriter::~H5mdWriter() {
  if (!impl_) return;
  Impl& m = *impl_;
  if (!m.closed) discard();
  if (m.comm != MPI_COMM_NULL) {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized) MPI_Comm_free(&m.comm);
  }
}

void H5mdWriter::write_static(const bodies::DiskStore& disks) {
  Impl& m = *impl_;
  TALUS_REQUIRE(!m.closed, "write_static after close");
  std::vector<Run> runs;
  const std::vector<Index> order = m.sorted_owned(disks, runs, "write_static");
  m.global_sum(0, m.static_written, "write_static called twice");
  const hsize_t n_all = static_cast<hsize_t>(m.n_total);
  std::vector<double> radius;
  std::vector<int> material;
  std::vector<std::int64_t> id;
  for (Index k : order) {
    radius.push_back(disks.radius()[k]);
    material.push_back(disks.material()[k]);
    id.push_back(disks.global_id()[k]);
  }
  const std::string radius_path = L::disk(L::kRadius), material_path = L::disk(L::kMaterial),
                    id_path = L::disk(L::kId);
  {
    Id d = m.create_dataset(radius_path, H5T_IEEE_F64LE, {n_all}, {}, {});
    m.set_unit(d.get(), "/" + radius_path, L::unit::kMetre);
  }
  m.create_dataset(material_path, H5T_STD_I32LE, {n_all}, {}, {});
  // H5MD's species of a disk is its material: the same dataset under the standard's name.
  const std::string species_path = L::disk(L::kSpecies);
  m.check_status(H5Lcreate_hard(m.file.get(), material_path.c_str(), m.file.get(),
                                species_path.c_str(), m.lcpl.get(), H5P_DEFAULT),
                 "cannot link " + species_path + " to " + material_path);
  m.create_dataset(id_path, H5T_STD_I64LE, {n_all}, {}, {});
  if (n_all > 0) {
    const hsize_t n = order.size();
    m.write_runs(radius_path, H5T_NATIVE_DOUBLE, {}, runs, n, radius.data());
    m.write_runs(material_path, H5T_NATIVE_INT, {}, runs, n, material.data());
    m.write_runs(id_path, H5T_NATIVE_INT64, {}, runs, n, id.data());
  }
  m.static_written = true;
}

void H5mdWriter::write_frame(std::int64_t step, Real time, const bodies::DiskStore& owned,
                             const std::vector<std::vector<double>>& fields,
                             const bodies::DiskStore* removed) {
  Impl& m = *impl_;
  TALUS_REQUIRE(!m.closed, "write_frame after close");
  // The removed disks keep their rows: their state at removal, after the owned ones.
  bodies::DiskStore combined;
  const bool with_removed = removed && removed->n_local() > 0;
  if (with_removed) {
    TALUS_REQUIRE(owned.size() == owned.n_local(), "write_frame: ghosts present");
    combined = owned;
    for (Index k = 0; k < removed->n_local(); ++k) combined.add_owned(removed->record(k));
  }
  const bodies::DiskStore& disks = with_removed ? combined : owned;
  TALUS_REQUIRE(fields.size() == m.info.disk_fields.size(),
                "write_frame: " + std::to_string(fields.size()) + " per-disk fields for the " +
                    std::to_string(m.info.disk_fields.size()) + " declared");
  for (const auto& field : fields)
    TALUS_REQUIRE(field.size() == static_cast<std::size_t>(disks.n_local()),
                  "write_frame: a per-disk field has " + std::to_string(field.size()) +
                      " values for " + std::to_string(disks.n_local()) +
                      " owned and removed disks");
  std::vector<Run> runs;
  const std::vector<Index> order = m.sorted_owned(disks, runs, "write_frame");
  if (!m.particles_created) m.create_particles();
  const hsize_t n = order.size();
  std::vector<double> pos, vel, ang, om;
  pos.reserve(2 * n);
  vel.reserve(2 * n);
  for (Index k : order) {
    pos.push_back(disks.position()[k].x());
    pos.push_back(disks.position()[k].y());
    vel.push_back(disks.velocity()[k].x());
    vel.push_back(disks.velocity()[k].y());
    ang.push_back(disks.angle()[k]);
    om.push_back(disks.omega()[k]);
  }
  std::vector<std::vector<double>> sorted(fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    sorted[i].reserve(n);
    for (Index k : order) sorted[i].push_back(fields[i][static_cast<std::size_t>(k)]);
  }
  const hsize_t f = m.frames.size();
  m.append_rows(L::disk_series(L::kPosition, L::kStep), H5T_NATIVE_INT64, 1, &step);
  m.append_rows(L::disk_series(L::kPosition, L::kTime), H5T_NATIVE_DOUBLE, 1, &time);
  struct Item {
    std::string name;
    const std::vector<double>* data;
    hsize_t width;
  };
  std::vector<Item> items{
      {L::kPosition, &pos, 2}, {L::kVelocity, &vel, 2}, {L::kAngle, &ang, 1}, {L::kOmega, &om, 1}};
  for (std::size_t i = 0; i < fields.size(); ++i)
    items.push_back({m.info.disk_fields[i].first, &sorted[i], 1});
  for (const Item& it : items) {
    const std::string path = L::disk_series(it.name, L::kValue);
    {
      Id d = m.open_dataset(path);
      Id fs(m.check(H5Dget_space(d.get()), "cannot get the dataspace of " + path), H5Sclose);
      std::vector<hsize_t> dims(it.width == 2 ? 3 : 2);
      m.check_status(H5Sget_simple_extent_dims(fs.get(), dims.data(), nullptr),
                     "cannot get the dimensions of " + path);
      dims[0] = f + 1;
      m.check_status(H5Dset_extent(d.get(), dims.data()), "cannot extend " + path);
    }
    if (m.n_total > 0)
      m.write_runs(path, H5T_NATIVE_DOUBLE, {f}, runs, n * it.width, it.data->data());
  }
  if (m.n_total > 0) m.create_frame_views(f);
  m.frames.emplace_back(step, time);
}

void H5mdWriter::write_contacts(std::int64_t step, Real time, const contacts::ContactList& contacts,
                                const bodies::DiskStore& disks, std::int64_t window_steps) {
  Impl& m = *impl_;
  TALUS_REQUIRE(!m.closed, "write_contacts after close");
  const std::size_t n = contacts.size();
  const auto& solve = contacts.solve();
  const auto& info = contacts.info();
  const Real dt = m.info.dt;
  bool bad = !(dt > 0) || info.size() != n;
  std::vector<std::int64_t> bi(n), bj(n);
  std::vector<double> point(2 * n), normal(2 * n), impulse(3 * n), force(2 * n), moment(n), gap(n);
  std::vector<std::uint8_t> bond(n);
  const bool windowed = window_steps > 1;
  std::vector<double> force_mean(windowed ? 2 * n : 0), moment_mean(windowed ? n : 0);
  (void)disks;
  // Rows in global key order (body_i, then body_j), whatever the rank count: all contacts of
  // a disk i are on the rank that owns i, so sorting locally and placing each disk's block
  // at its global offset (a distributed prefix over the global ids) gives one order.
  std::vector<std::size_t> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = k;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return info[a].key < info[b].key; });
  // Body ids come from the contact keys (global ids), which stay valid when disks migrate
  // and the local indices change at the end of a step.
  for (std::size_t r = 0; r < n && !bad; ++r) {
    const std::size_t k = r;  // row in this rank's buffers
    const auto& s = solve[order[r]];
    const auto& c = info[order[r]];
    bi[k] = c.key.a;
    bj[k] = c.wall >= 0 ? -1 - static_cast<std::int64_t>(c.wall) : c.key.b;
    point[2 * k] = c.point.x();
    point[2 * k + 1] = c.point.y();
    normal[2 * k] = s.n.x();
    normal[2 * k + 1] = s.n.y();
    impulse[3 * k] = s.rn;
    impulse[3 * k + 1] = s.rt;
    impulse[3 * k + 2] = s.rs;
    // Force of impulses (rn, rt) over a duration, in the global frame.
    const auto force_of = [&](Real rn, Real rt, Real span) {
      return Vec2((rn * s.n + rt * perp_cw(s.n)) / span);
    };
    const Vec2 fo = force_of(s.rn, s.rt, dt);
    force[2 * k] = fo.x();
    force[2 * k + 1] = fo.y();
    moment[k] = s.rs / dt;
    gap[k] = c.gap;
    bond[k] = static_cast<std::uint8_t>(c.bond);
    if (windowed) {
      // The window's mean force in the snapshot's frame (n of this step: over a window of a
      // few milliseconds a contact's normal turns by a negligible angle).
      const Real span = static_cast<Real>(window_steps) * dt;
      const Vec2 fm = force_of(c.window_rn, c.window_rt, span);
      force_mean[2 * k] = fm.x();
      force_mean[2 * k + 1] = fm.y();
      moment_mean[k] = c.window_rs / span;
    }
  }
  m.global_sum(0, bad,
               "write_contacts: needs OutputInfo::dt > 0 and contacts whose bodies are in the "
               "disk store");
  std::int64_t local = static_cast<std::int64_t>(n), total = 0;
  MPI_Allreduce(&local, &total, 1, MPI_INT64_T, MPI_SUM, m.comm);
  const std::vector<Run> runs = m.contact_runs(bi);

  const std::string g = L::contact_frame(m.n_contact_frames);
  {
    Id grp = m.create_group(g);
    m.attr_i64(grp.get(), "/" + g, L::kStepAttribute, step);
    m.attr_f64(grp.get(), "/" + g, L::kTimeAttribute, time);
    if (windowed) {
      m.attr_i64(grp.get(), "/" + g, L::kWindowStepsAttribute, window_steps);
      m.attr_f64(grp.get(), "/" + g, L::kWindowSecondsAttribute,
                 static_cast<double>(window_steps) * dt);
    }
  }
  struct Item {
    const char* name;
    hid_t file_type, mem_type;
    hsize_t width;
    const void* data;
    const char* unit;
    bool window_only = false;  ///< written only with a force window
  };
  namespace C = L::contact;
  namespace U = L::unit;
  const Item items[] = {
      {C::kBodyI, H5T_STD_I64LE, H5T_NATIVE_INT64, 1, bi.data(), U::kNone, false},
      {C::kBodyJ, H5T_STD_I64LE, H5T_NATIVE_INT64, 1, bj.data(), U::kNone, false},
      {C::kPoint, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, point.data(), U::kMetre, false},
      {C::kNormal, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, normal.data(), U::kNone, false},
      {C::kImpulse, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, impulse.data(), U::kImpulses, false},
      {C::kForce, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, force.data(), U::kForce, false},
      {C::kMoment, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, moment.data(), U::kMoment, false},
      {C::kGap, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, gap.data(), U::kMetre, false},
      {C::kBond, H5T_STD_U8LE, H5T_NATIVE_UINT8, 1, bond.data(), U::kNone, false},
      {C::kForceMean, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, force_mean.data(), U::kForce, true},
      {C::kMomentMean, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, moment_mean.data(), U::kMoment, true},
  };
  for (const Item& it : items) {
    if (it.window_only && !windowed) continue;
    const std::string path = g + "/" + it.name;
    std::vector<hsize_t> dims{static_cast<hsize_t>(total)};
    if (it.width > 1) dims.push_back(it.width);
    {
      Id d = m.create_dataset(path, it.file_type, dims, {}, {});
      m.set_unit(d.get(), "/" + path, it.unit);
    }
    if (total > 0) m.write_runs(path, it.mem_type, {}, runs, n * it.width, it.data);
  }
  m.write_contact_pairs(step, time, bi, bj);
  ++m.n_contact_frames;
}

void H5mdWriter::declare_extra_observables(
    const std::string& group, const std::vector<std::pair<std::string, std::string>>& names) {
  Impl& m = *impl_;
  TALUS_REQUIRE(!m.observables_created, "declare_extra_observables after the first row");
  m.extra_group = group;
  m.extra_names = names;
}

void H5mdWriter::write_attributes(const std::string& group,
                                  const std::vector<std::pair<std::string, double>>& numbers,
                                  const std::vector<std::pair<std::string, std::string>>& strings) {
  Impl& m = *impl_;
  TALUS_REQUIRE(!m.closed, "write_attributes after close");
  Id g = H5Lexists(m.file.get(), group.c_str(), H5P_DEFAULT) > 0 ? m.open_group(group)
                                                                 : m.create_group(group);
  for (const auto& [name, v] : numbers) m.attr_f64(g.get(), "/" + group, name, v);
  for (const auto& [name, v] : strings) m.attr_str(g.get(), "/" + group, name, v);
}

void H5mdWriter::append_observables(const solver::StepReport& r,
                                    const std::vector<bodies::Wall>& walls,
                                    const std::vector<double>& extra, double wall_seconds) {
  Impl& m = *impl_;
  TALUS_REQUIRE(extra.size() == m.extra_names.size(),
                "append_observables: " << extra.size() << " extra values for "
                                       << m.extra_names.size() << " declared");
  TALUS_REQUIRE(!m.closed, "append_observables after close");
  if (!m.observables_created) {
    m.create_observables(walls);
    if (!m.walls_written) m.write_wall_geometry(walls);
  }
  TALUS_REQUIRE(walls.size() == m.n_walls, "append_observables: the number of walls changed from "
                                               << m.n_walls << " to " << walls.size());
  m.obs_step.push_back(r.step);
  m.obs_time.push_back(r.time);
  const std::int64_t ints[] = {r.n_contacts,
                               r.n_active,
                               r.solve.sweeps,
                               r.solve.converged ? 1 : 0,
                               r.bonds_intact,
                               r.bonds_broken_tension,
                               r.bonds_broken_sliding,
                               r.bonds_broken_rolling,
                               r.links,
                               r.solve.not_converged_steps,
                               r.solve.guard_extended_steps};
  const double reals[] = {r.solve.crit_sum_n, r.solve.crit_quad, r.solve.residual,
                          r.kinetic_energy,   r.max_penetration, wall_seconds};
  // The values in the order of layout::kRunObservables, the integer ones then the real ones.
  static_assert(std::size(ints) == layout::count_run_observables(true) &&
                std::size(reals) == layout::count_run_observables(false));
  std::size_t ii = 0, ir = 0, iw = 0;
  for (Series& s : m.series) {
    if (s.extra >= 0) {
      s.dvalues.push_back(extra[static_cast<std::size_t>(s.extra)]);
    } else if (s.width == 2) {
      const bodies::Wall& w = walls[iw / 2];
      const Vec2 v = (iw % 2 == 0) ? w.displacement() : w.reaction();
      s.dvalues.push_back(v.x());
      s.dvalues.push_back(v.y());
      ++iw;
    } else if (s.integer) {
      s.ivalues.push_back(ints[ii++]);
    } else {
      s.dvalues.push_back(reals[ir++]);
    }
  }
  if (m.obs_step.size() >= kObservableFlushRows) m.flush_observables();
}

void H5mdWriter::close(const std::string& stop_reason) {
  Impl& m = *impl_;
  TALUS_REQUIRE(!m.closed, "close called twice");
  m.flush_observables();
  {
    // How the run ended, at the root (a resumed run's file has none yet: the checkpoint's copy
    // is taken before any close; replaced all the same).
    const hid_t root = m.file.get();
    for (const char* name : {L::kCompletedAttribute, L::kStopReasonAttribute})
      if (H5Aexists(root, name) > 0)
        m.check_status(H5Adelete(root, name), "cannot replace /@" + std::string(name));
    const std::int32_t completed = stop_reason == L::kCompletedReason ? 1 : 0;
    Id sp = m.scalar_space(L::kCompletedAttribute);
    m.attr_raw(root, "/", L::kCompletedAttribute, H5T_STD_I32LE, H5T_NATIVE_INT32, sp.get(),
               &completed);
    m.attr_str(root, "/", L::kStopReasonAttribute, stop_reason);
  }
  m.dxpl.reset();
  m.lcpl.reset();
  int ok = m.file.close() ? 1 : 0, all_ok = 0;
  MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, m.comm);
  if (!all_ok) {
    m.closed = false;  // the destructor removes the temporary file
    m.fail("cannot close the file");
  }
  // Both files or neither: the XDMF is written complete under a temporary name, renamed into
  // place, then the run file; a failure at any point removes what this close made and leaves
  // the files of an earlier run as they were (but for a failed last rename, below).
  std::string error;
  if (m.rank == 0) {
    const std::string xdmf = m.xdmf_path(), xdmf_tmp = xdmf + ".tmp";
    const bool with_xdmf = m.static_written && !m.frames.empty() && m.n_total > 0;
    try {
      if (with_xdmf) {
        m.write_xdmf();
        core::move_into_place(xdmf_tmp, xdmf);  // removes the temporary when it fails
      }
      try {
        h5::commit_temporary(m.tmp_path, m.info.path);  // removes the file when it fails
      } catch (const std::exception& e) {
        if (with_xdmf) std::remove(xdmf.c_str());  // no companion without its run file
        throw RuntimeError(std::string(e.what()) +
                           (with_xdmf ? " (the new " + xdmf + " is removed with it)" : ""));
      }
      std::error_code ec;
      if (!with_xdmf && !std::filesystem::is_directory(xdmf, ec))
        std::remove(xdmf.c_str());  // no stale companion of an earlier run
    } catch (const std::exception& e) {
      std::remove(m.tmp_path.c_str());
      error = e.what();
    }
  }
  int len = static_cast<int>(error.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, m.comm);
  error.resize(static_cast<std::size_t>(len));
  if (len > 0) MPI_Bcast(error.data(), len, MPI_CHAR, 0, m.comm);
  m.closed = true;
  if (len > 0) throw RuntimeError(error);
}

}  // namespace talus::io
