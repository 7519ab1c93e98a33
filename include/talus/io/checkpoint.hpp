// Checkpoints of `talus run` and `talus prepare` (docs/output.md "Checkpoints").
//
// A checkpoint is a folder <stem>.checkpoint/step-<k>/ next to the output file, holding
//   state.h5   every rank's state (core::Archive bytes) in one dataset, written collectively
//              through the MPI-IO driver, with per-rank offsets and FNV-1a checksums, the
//              step, the rank count and the build;
//   output.h5  a copy of the output's temporary file as it was at that step.
// It is written as step-<k>.tmp/ and renamed when complete, so a job killed while writing
// leaves no folder that looks finished; the newest `keep` folders are kept. Restoring takes
// the newest folder whose checksums hold and falls back to the one before (with a warning
// that names the bad one and why). A checkpoint of another rank count gives every rank all
// the saved states (the caller merges them). All functions are collective over `comm`.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

namespace talus::io {

class Checkpoints {
 public:
  /// `folder`: <output dir>/<stem>.checkpoint. Nothing is created until write().
  Checkpoints(std::string folder, MPI_Comm comm, int keep = 2);

  const std::string& folder() const { return folder_; }

  /// Whether `folder` holds a complete checkpoint (not collective: any process may ask).
  static bool exist(const std::string& folder);

  /// Writes the checkpoint of `step`: this rank's `state` and a copy of `output_tmp` (the
  /// output's temporary file, flushed by the caller). Removes all but the newest `keep`.
  /// Returns the folder written.
  std::string write(std::int64_t step, const std::vector<char>& state,
                    const std::string& output_tmp);

  /// Finds the newest valid checkpoint, copies its output to `output_tmp` and returns its
  /// step; returns -1 when there is none (an invalid one is reported and skipped). Throws
  /// RuntimeError when checkpoints exist but none is usable. `states`: this rank's state
  /// alone when the checkpoint was written on this rank count, else every saved rank's state
  /// (on every rank); saved_ranks() tells which.
  std::int64_t restore(std::vector<std::vector<char>>& states, const std::string& output_tmp);
  /// The rank count of the checkpoint that restore() took.
  int saved_ranks() const { return saved_ranks_; }

  /// Steps of the complete checkpoint folders, newest first (rank 0 lists, all ranks get it).
  std::vector<std::int64_t> list() const;

  /// Removes the folder and everything in it (after a run that completed).
  void remove_all();

 private:
  std::string step_folder(std::int64_t step) const;
  /// Reads and checks one checkpoint; "" when valid, else why not.
  std::string try_restore(std::int64_t step, std::vector<std::vector<char>>& states,
                          const std::string& output_tmp);

  std::string folder_;
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1, keep_ = 2, saved_ranks_ = 0;
};

}  // namespace talus::io
