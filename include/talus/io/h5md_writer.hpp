// The run's HDF5 output in the H5MD 1.1 layout, written through the parallel HDF5 API
// (MPI-IO driver) even on one rank, plus an XDMF companion file so ParaView opens the frames.
// All member functions are collective: every rank calls them in the same order.
// The file is written as "<path>.tmp" and renamed to <path> by close(), with its XDMF
// companion (both or neither); a writer destroyed without close() (an error path) removes the
// temporary file, so no half-written output remains and an existing file at <path> is never
// touched before a run completes. close() records whether the run completed (talus_completed,
// talus_stop_reason: docs/output.md).
#pragma once

#include <mpi.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "talus/bodies/disk_store.hpp"
#include "talus/bodies/wall.hpp"
#include "talus/contacts/contact_list.hpp"
#include "talus/core/archive.hpp"
#include "talus/solver/simulation.hpp"

namespace talus::io {

struct OutputInfo {
  std::string path;          ///< final file path (…/name.h5)
  std::string scene_text;    ///< resolved scene (TOML), stored under parameters/
  std::string scene_file;    ///< path of the scene file
  std::string command_line;  ///< how talus was called
  std::string kernel;        ///< sweep kernel name
  std::vector<std::string> wall_names;
  std::vector<std::string> material_names;
  Real dt = 0;                ///< s, to turn impulses into forces
  bool periodic_x = false;    ///< periodic along x (particles/disks/box boundary)
  Real x_min = 0, x_max = 0;  ///< m, the periodic interval along x (when periodic_x)
  /// A protocol's per-disk fields written with every frame, (name, unit): the series
  /// particles/disks/<name> ([F, N] float64, sharing position's step and time) and an XDMF
  /// attribute of that name (docs/output.md).
  std::vector<std::pair<std::string, std::string>> disk_fields;
};

class H5mdWriter {
 public:
  /// Collective over `comm`. Creates "<path>.tmp" with h5md/ metadata and parameters/.
  H5mdWriter(const OutputInfo& info, MPI_Comm comm);
  /// Resumes a run's output: reopens "<info.path>.tmp" (the copy a checkpoint kept of it) and
  /// continues it from the bookkeeping that `checkpoint` saved in `state`. Collective.
  H5mdWriter(const OutputInfo& info, MPI_Comm comm, core::Archive& state);
  ~H5mdWriter();
  H5mdWriter(const H5mdWriter&) = delete;
  H5mdWriter& operator=(const H5mdWriter&) = delete;

  /// Radii, materials and global ids of the owned disks, once (fixed in time).
  void write_static(const bodies::DiskStore& disks);
  /// A frame: positions, angles, velocities, angular velocities of the owned disks, in
  /// global-id order, at (step, time); and the frame's views for the XDMF companion
  /// (xdmf/frames/<frame>/: virtual datasets onto the frame's rows, docs/output.md).
  /// `fields`: the values of OutputInfo::disk_fields, one vector per field indexed like the
  /// owned disks, then the removed ones (n_local of both values each). `removed`: the disks
  /// this rank removed from the run (solver::Simulation::remove_disks), whose rows hold their
  /// state at removal (zero velocities).
  void write_frame(std::int64_t step, Real time, const bodies::DiskStore& disks,
                   const std::vector<std::vector<double>>& fields = {},
                   const bodies::DiskStore* removed = nullptr);
  /// The contacts owned by this rank: body global ids (wall: -1 - wall index), contact point,
  /// normal, impulses N T S, forces, gap, bond state, at (step, time). With
  /// window_steps > 1 also each contact's mean force and moment over the last window_steps
  /// steps (its window sums, ContactInfo::window_*, over window_steps dt), `force_mean` and
  /// `moment_mean`, and the group attributes `window_steps` and `window_seconds`.
  void write_contacts(std::int64_t step, Real time, const contacts::ContactList& contacts,
                      const bodies::DiskStore& disks, std::int64_t window_steps = 0);
  /// Declares a protocol's own observables (name, unit), written as float64 series under
  /// observables/<group>/<name>; call before the first append_observables. Collective.
  void declare_extra_observables(const std::string& group,
                                 const std::vector<std::pair<std::string, std::string>>& names);
  /// One row of observables: the step report, each wall's position and reaction, and the
  /// declared extra observables (`extra`, in declaration order; the same on every rank).
  /// `wall_seconds`: wall-clock time since the start of the run (s), as rank 0 measures it.
  void append_observables(const solver::StepReport& report, const std::vector<bodies::Wall>& walls,
                          const std::vector<double>& extra = {}, double wall_seconds = 0.0);
  /// Attributes on a group (created if needed), e.g. a run summary. Collective: every rank
  /// passes the same values.
  void write_attributes(const std::string& group,
                        const std::vector<std::pair<std::string, double>>& numbers,
                        const std::vector<std::pair<std::string, std::string>>& strings);
  /// Records how the run ended in the root attributes `talus_completed` (int32, 1 when
  /// `stop_reason` is "completed", else 0) and `talus_stop_reason` (e.g. "completed",
  /// "signal 15", "failed: ..."; the same on every rank), flushes and closes the file, then
  /// writes the XDMF companion ("<path without .h5>.xdmf") as "<xdmf>.tmp" and renames both
  /// into place: both or neither (a failure removes both temporaries and leaves any earlier
  /// files untouched, then throws RuntimeError). Collective.
  void close(const std::string& stop_reason = "completed");

  /// An error path's end of the output, what the destructor does without close(): closes the
  /// file and removes "<path>.tmp" (the final path is untouched). False when HDF5 could not
  /// close the file (a full disk without room even for the close's writes, after the file is
  /// truncated): HDF5 then keeps a half-closed file that its own clean-up at MPI_Finalize
  /// crashes on, so the caller must end the process without finalizing MPI (an abort).
  /// Collective.
  bool discard();

  /// For a checkpoint: writes the buffered observables, flushes the file so that a copy of
  /// "<path>.tmp" holds everything written so far, and saves the bookkeeping. Collective.
  void checkpoint(core::Archive& state);
  /// The temporary file being written ("<path>.tmp").
  std::string temporary_path() const;

 private:
  /// Both constructors: creates "<path>.tmp", or reopens it and loads `resume`.
  void open(const OutputInfo& info, MPI_Comm comm, core::Archive* resume);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace talus::io
