// Test protocols: what drives a run beyond the scene's fixed loads and drives (stages,
// loads that follow the sample, stop criteria, observables and a summary). The run loop
// (app/run_driver.cpp) calls them around each step; a protocol never calls MPI itself: global
// quantities go through the simulation's Coupling (sum / max), which is the identity on one
// rank. Every member function is collective: all ranks call it in the same order.
//
// Registry: a scene selects its protocol by its section ([biaxial], [shear]; `talus prepare`
// for [sample]); see make_protocol_run in protocols/registry.hpp.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "talus/core/archive.hpp"
#include "talus/core/json.hpp"
#include "talus/scenes/build.hpp"
#include "talus/solver/simulation.hpp"

namespace talus::io {
class H5mdWriter;
}

namespace talus::protocols {

/// Where the run's files go, for a protocol's own outputs.
struct RunFiles {
  std::string output_dir;   ///< the run's output folder
  std::string output_stem;  ///< output file name without ".h5"
  std::string scene_file;
  std::string command_line;
  bool overwrite = false;
};

/// A protocol's run summary: the driver writes it once, on rank 0, as <stem>.summary.json (or
/// `file`) in the output folder through write-then-rename, after the output file is in place:
/// the fields talus_version, scene and command_line first, then `fields` in their order.
struct Summary {
  std::string file;   ///< file name in the output folder; "" : <output stem>.summary.json
  core::Json fields;  ///< an object: the protocol's own fields
};

/// One observable of a protocol: a per-step scalar of the observable rows.
struct Observable {
  std::string name;
  std::string unit;               ///< "N m-1", "m s-1", "" (dimensionless)
  std::function<double()> value;  ///< its value after the last step (the same on every rank)
};

/// A protocol's per-disk field, written with every frame as particles/disks/<name> (the
/// landslide's slip and submerged fraction: state the disks' own series do not hold).
struct DiskField {
  std::string name;  ///< lower-case letters, digits, _ (not one of the disks' own series)
  std::string unit;  ///< "m", "" (dimensionless)
};

class Protocol {
 public:
  Protocol() = default;
  // Not copyable: the observables' getters point at this object.
  Protocol(const Protocol&) = delete;
  Protocol& operator=(const Protocol&) = delete;
  virtual ~Protocol() = default;
  /// Name of the observable group and of the protocol ("biaxial", "preparation").
  virtual std::string name() const = 0;
  /// Once, after the decomposition has distributed the disks, before the first step.
  virtual void start(solver::Simulation& sim) = 0;
  /// Before each step: loads and drives of the coming step.
  virtual void before_step(solver::Simulation& sim) = 0;
  /// After each step: observables; returns true when the protocol is complete.
  virtual bool after_step(solver::Simulation& sim) = 0;
  /// The protocol's observables, declared once as one list (name, unit, getter) and written
  /// under observables/<name()>/<observable>: the writer's columns and every row come from it.
  /// Called once (the list is kept); the getters read the protocol's own state.
  virtual std::vector<Observable> observables() const = 0;
  /// The observables' (name, unit), in the list's order (for the writer).
  std::vector<std::pair<std::string, std::string>> columns() const;
  /// Their values after the last step, in the list's order (one observable row).
  std::vector<double> values() const;
  /// The protocol's per-disk fields, declared once (none by default).
  virtual std::vector<DiskField> disk_fields() const { return {}; }
  /// Their values at a frame: one vector per field of disk_fields(), indexed like the owned
  /// disks, then the removed ones (Simulation::removed_disks()). Called at every frame.
  virtual std::vector<std::vector<double>> disk_field_values(const solver::Simulation&) const {
    return {};
  }
  /// A short text for the progress line (e.g. "stage shear  eps1 0.012  phi 27.3 deg").
  virtual std::string progress() const = 0;
  /// Fraction of the protocol done, in [0, 1] (for the time left), or < 0 when unknown.
  virtual double fraction_done() const = 0;
  /// After the last step, before the output file is closed: summary attributes.
  virtual void finish(solver::Simulation& sim, io::H5mdWriter& writer) = 0;
  /// The run's summary (after finish()), or none: written by the driver (Summary). Called on
  /// every rank; rank 0's is written.
  virtual std::optional<Summary> summary() const { return std::nullopt; }
  /// After the output file and the summary are in place: the protocol's other files (the
  /// preparation's sample). Returns "" or an error message; only rank 0 writes, the driver
  /// shares the outcome.
  virtual std::string write_files(const RunFiles&, int /*rank*/) { return ""; }
  /// Non-empty when the protocol ended the run early because its test is no longer valid (the
  /// biaxial sample leaking through its membranes): after_step returned true, the output and
  /// the protocol's files (summary "completed": false) are written, then the run fails with
  /// this message (exit 1) and its checkpoints are removed (a rerun would fail the same way).
  virtual std::string failure() const { return {}; }
  /// Saves or loads the protocol's evolving state (stage, windows, recorded rows) between two
  /// steps. A restart builds the protocol from the scene, calls start(), restores the
  /// simulation and then calls this to load: what start() derives from the scene need not be
  /// saved, what the steps change must be.
  virtual void checkpoint(core::Archive& ar) = 0;

 private:
  const std::vector<Observable>& observable_list() const;
  mutable std::vector<Observable> observables_;  ///< observables(), once
  mutable bool have_observables_ = false;
};

/// A run plan with its protocol.
struct ProtocolRun {
  scenes::RunPlan plan;  ///< n_steps is a cap (INT64_MAX when the scene sets none)
  std::unique_ptr<Protocol> protocol;
  std::string output_path;  ///< where the run's H5MD file goes ("" : the usual -o folder)
  /// The materials' names when the protocol adds materials to the scene's (the landslide's
  /// weakened disks); empty: the scene's.
  std::vector<std::string> material_names;
};

}  // namespace talus::protocols
