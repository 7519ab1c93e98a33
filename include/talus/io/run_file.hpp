// Reading back a talus run's output file (the H5MD layout of H5mdWriter, docs/output.md): the
// one C++ reader of run files, on which `talus analyse` is built. Serial and read-only, through
// h5::Reader: a missing or malformed object is bad input (InputError "PATH: not a valid talus
// output file: ..."), a failure to read an object that exists an I/O failure (RuntimeError).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "talus/contacts/law_table.hpp"
#include "talus/core/types.hpp"
#include "talus/h5/hdf5_file.hpp"

namespace talus::io {

/// A contact snapshot `contacts/frames/NNNNNN` (attributes step, time).
struct ContactSnapshot {
  std::int64_t index = 0;  ///< NNNNNN
  std::string group;       ///< contacts/frames/NNNNNN
  std::int64_t step = 0;
  Real time = 0;
  std::optional<std::size_t> frame;  ///< the particle frame of the same step
};

/// The box of `particles/disks/box`: periodic along x or not.
struct RunBox {
  bool periodic = false;
  Real x_min = 0, period = 0;
  /// The minimum image of a difference of x (dx itself when not periodic).
  Real min_image(Real dx) const;
};

/// The material-pair laws of a run, read from its resolved scene text `parameters/scene`.
struct RunLaws {
  std::vector<std::string> materials;   ///< names, by material id
  std::vector<contacts::PairLaw> laws;  ///< materials^2 (a * m + b); `defined` when in the scene
  bool any = false;                     ///< some [[laws]] entry was read
  std::vector<int> wall_material;       ///< per wall, -1 when unknown
  /// The law of the pair of material ids, nullptr when out of range or not defined.
  const contacts::PairLaw* law(int a, int b) const;
};

/// A talus run's output file, open read-only.
class RunFile {
 public:
  /// Opens PATH. InputError "PATH: not found (expected the HDF5 output file of a talus run)"
  /// or "PATH: not an HDF5 file (expected the output file of a talus run)"; RuntimeError
  /// "cannot open PATH".
  explicit RunFile(const std::string& path);

  const std::string& path() const { return reader_.path; }
  /// Datasets and attributes by path (kind "talus output file").
  const h5::Reader& reader() const { return reader_; }
  [[noreturn]] void bad(const std::string& what) const { reader_.bad(what); }

  /// `particles/disks/radius` [N] (m).
  std::vector<Real> radii() const;
  /// `particles/disks/material` [N], or material 0 for each of the `n` disks without it.
  std::vector<int> disk_materials(std::size_t n) const;
  /// `particles/disks/position/step`: the step of each particle frame.
  std::vector<std::int64_t> frame_steps() const;
  /// The attributes `boundary` and `x_range` of `particles/disks/box`.
  RunBox box() const;
  /// The `parameters` attribute `materials` (empty when missing).
  std::vector<std::string> material_names() const;
  /// The walls' group names under parameters/walls/ and observables/walls/: the `parameters`
  /// attribute `wall_names`, "/" replaced by "_", an empty name as "wall_K".
  std::vector<std::string> wall_names() const;
  /// The laws of the scene's [[laws]] (toml++; a missing key keeps its default) between
  /// `materials` (the scene's [[materials]] names when empty), and each wall's material: the
  /// attribute `material` of `parameters/walls/<name>`, else the scene's [[walls]] entry of
  /// the same index. A [[laws]] entry naming an unknown material is skipped with a warning.
  RunLaws laws(std::vector<std::string> materials, const std::vector<std::string>& walls) const;
  /// The steps of the observables rows (`observables/n_contacts/step`; empty when missing).
  std::vector<std::int64_t> observable_steps() const;
  /// The contact snapshots in index order, each matched to the particle frame of its step in
  /// `frame_steps`; links of `contacts/frames` that are not NNNNNN are skipped with a warning.
  std::vector<ContactSnapshot> contact_snapshots(
      const std::vector<std::int64_t>& frame_steps) const;

 private:
  h5::Id file_;
  h5::Reader reader_;
};

}  // namespace talus::io
