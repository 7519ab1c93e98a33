// The layout of a run's output file (H5MD 1.1, docs/output.md), declared once for C++: the
// paths of its groups and datasets, the names of their attributes, the units, the run's own
// observables and the arrays of the XDMF companion. H5mdWriter writes the file from these
// names, its XDMF companion refers to them, and RunFile (with `talus analyse` on it) reads
// them back; tools/talus_h5.py is the same declaration for the Python tools, and
// tests/tools/test_talus_h5.py checks it against the files the binary writes.
//
// Paths are relative to the file's root (no leading '/'); the writer's messages and
// attribute "where"s put a '/' in front. Header-only, no HDF5 types: a dataset's HDF5 type is
// the writer's business (docs/output.md gives both).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

namespace talus::io::layout {

// ---- units (the `unit` attribute's strings, SI per unit thickness) ----------------------
/// H5MD's units module (h5md/modules/units, below): a scalar variable-length ASCII string on
/// the `value` and `time` datasets of an element (on the dataset of a fixed one) that has a
/// physical dimension.
inline constexpr char kUnitAttribute[] = "unit";
namespace unit {
inline constexpr char kNone[] = "";  ///< no unit attribute is written
inline constexpr char kSecond[] = "s";
inline constexpr char kMetre[] = "m";
inline constexpr char kMetrePerSecond[] = "m s-1";
inline constexpr char kRadian[] = "rad";
inline constexpr char kRadianPerSecond[] = "rad s-1";
inline constexpr char kForce[] = "N m-1";   ///< force per unit thickness
inline constexpr char kMoment[] = "N";      ///< moment per unit thickness
inline constexpr char kEnergy[] = "J m-1";  ///< energy per unit thickness
/// The three impulses of a contact, N and T per unit thickness, S a moment's impulse.
inline constexpr char kImpulses[] = "N s m-1, N s m-1, N s";
}  // namespace unit

/// A fixed-width decimal index: "000042" (the names of contact snapshots and XDMF frames).
inline std::string index_name(std::int64_t k) {
  char name[32];
  std::snprintf(name, sizeof name, "%06lld", static_cast<long long>(k));
  return name;
}

// ---- the root: how the run ended ----------------------------------------------------------
inline constexpr char kCompletedAttribute[] = "talus_completed";     ///< int32 1/0
inline constexpr char kStopReasonAttribute[] = "talus_stop_reason";  ///< "completed", ...
inline constexpr char kCompletedReason[] = "completed";

// ---- h5md/ (H5MD metadata) ----------------------------------------------------------------
inline constexpr char kH5md[] = "h5md";
inline constexpr char kH5mdVersionAttribute[] = "version";  ///< int32 [2]
inline constexpr int kH5mdVersion[2] = {1, 1};
inline constexpr char kAuthor[] = "h5md/author";    ///< attributes name, email
inline constexpr char kCreator[] = "h5md/creator";  ///< attributes name, version
inline constexpr char kNameAttribute[] = "name";
inline constexpr char kEmailAttribute[] = "email";
inline constexpr char kVersionAttribute[] = "version";
inline constexpr char kCreatorName[] = "talus";
/// The H5MD modules that apply to the file (H5MD 1.1, "Modules"): h5md/modules/<name>, each
/// with a `version` attribute (int32 [2], major and minor).
inline constexpr char kModules[] = "h5md/modules";
/// The units module (version 1.0): attribute `system` (scalar variable-length string) "SI";
/// every dimensionful dataset carries a `unit` attribute.
inline constexpr char kUnitsModule[] = "h5md/modules/units";
inline constexpr int kUnitsModuleVersion[2] = {1, 0};
inline constexpr char kSystemAttribute[] = "system";
inline constexpr char kUnitSystem[] = "SI";

// ---- particles/disks/ ---------------------------------------------------------------------
inline constexpr char kParticles[] = "particles";
inline constexpr char kDisks[] = "particles/disks";
/// The parts of a H5MD time series group: <series>/{step, time, value}.
inline constexpr char kStep[] = "step";
inline constexpr char kTime[] = "time";
inline constexpr char kValue[] = "value";
/// The disks' own series ([F, N, 2] or [F, N]) and their fixed datasets ([N]).
inline constexpr char kPosition[] = "position";
inline constexpr char kVelocity[] = "velocity";
inline constexpr char kAngle[] = "angle";
inline constexpr char kOmega[] = "omega";
inline constexpr char kRadius[] = "radius";
inline constexpr char kMaterial[] = "material";
inline constexpr char kId[] = "id";
/// H5MD's `species` element, [N] int32: a hard link to `material` (the material index; the
/// names are the `parameters` attribute `materials`).
inline constexpr char kSpecies[] = "species";

/// particles/disks/<name> (a fixed dataset, or a series' group).
inline std::string disk(const std::string& name) {
  return std::string(kDisks) + "/" + name;
}
/// particles/disks/<series>/<part> (part: kStep, kTime, kValue).
inline std::string disk_series(const std::string& series, const char* part) {
  return disk(series) + "/" + part;
}

/// The simulation box, particles/disks/box: attributes dimension (int32), boundary
/// (string [2]: kPeriodic or kNonPeriodic per axis), x_range (float64 [2], periodic only);
/// dataset edges [2] (periodic only).
inline constexpr char kBox[] = "particles/disks/box";
inline constexpr char kBoxEdges[] = "particles/disks/box/edges";
inline constexpr char kDimensionAttribute[] = "dimension";
inline constexpr char kBoundaryAttribute[] = "boundary";
inline constexpr char kXRangeAttribute[] = "x_range";
inline constexpr char kPeriodic[] = "periodic";
inline constexpr char kNonPeriodic[] = "none";
inline constexpr int kDimension = 2;

// ---- contacts/ (talus-specific) -----------------------------------------------------------
inline constexpr char kContacts[] = "contacts";
inline constexpr char kContactFrames[] = "contacts/frames";
/// contacts/frames/NNNNNN, the contact snapshot of index `k`.
inline std::string contact_frame(std::int64_t k) {
  return std::string(kContactFrames) + "/" + index_name(k);
}
/// The contact snapshot of a name under contacts/frames (as listed there).
inline std::string contact_frame(const std::string& name) {
  return std::string(kContactFrames) + "/" + name;
}
/// A snapshot's attributes: step (int64), time (float64); with a force window also
/// window_steps (int64) and window_seconds (float64).
inline constexpr char kStepAttribute[] = "step";
inline constexpr char kTimeAttribute[] = "time";
inline constexpr char kWindowStepsAttribute[] = "window_steps";
inline constexpr char kWindowSecondsAttribute[] = "window_seconds";
/// A snapshot's datasets, one row per contact.
namespace contact {
inline constexpr char kBodyI[] = "body_i";
inline constexpr char kBodyJ[] = "body_j";  ///< a disk's global id, or -1 - wall index
inline constexpr char kPoint[] = "point";
inline constexpr char kNormal[] = "normal";
inline constexpr char kImpulse[] = "impulse";
inline constexpr char kForce[] = "force";
inline constexpr char kMoment[] = "moment";
inline constexpr char kGap[] = "gap";
inline constexpr char kBond[] = "bond";
inline constexpr char kForceMean[] = "force_mean";    ///< with a force window only
inline constexpr char kMomentMean[] = "moment_mean";  ///< with a force window only
}  // namespace contact

// ---- connectivity/ (H5MD 1.1 "Connectivity group") ----------------------------------------
inline constexpr char kConnectivity[] = "connectivity";
/// The disk-disk contacts of each contact snapshot as a time-dependent list of pairs (H5MD
/// 1.1, "Storage of particles and tuples lists"): step [S] int64, time [S] float64 (s), value
/// [S, P, 2] int64 (P: the most pairs of a snapshot; a snapshot's rows past its own pairs are
/// the fill value), attribute particles_group (an object reference to particles/disks). Row k
/// is contacts/frames/<k>'s contacts between two disks (body_j >= 0), in its order.
inline constexpr char kContactPairs[] = "connectivity/contacts";
inline constexpr char kParticlesGroupAttribute[] = "particles_group";
inline constexpr std::int64_t kPairFill = -1;

// ---- observables/ -------------------------------------------------------------------------
inline constexpr char kObservables[] = "observables";
inline constexpr char kWallObservables[] = "observables/walls";
/// observables/<name> (<name> may be "<protocol>/<observable>").
inline std::string observable(const std::string& name) {
  return std::string(kObservables) + "/" + name;
}
/// observables/<name>/<part>.
inline std::string observable(const std::string& name, const char* part) {
  return observable(name) + "/" + part;
}
/// A wall's observables: observables/walls/<wall>/{position, force}, [R, 2] float64.
inline constexpr char kWallPosition[] = "position";
inline constexpr char kWallForce[] = "force";
inline std::string wall_observable(const std::string& wall, const char* quantity) {
  return std::string(kWallObservables) + "/" + wall + "/" + quantity;
}
inline std::string wall_observable(const std::string& wall, const char* quantity,
                                   const char* part) {
  return wall_observable(wall, quantity) + "/" + part;
}

/// The type of an observable's values.
enum class ValueType { int64, uint8, float64 };
/// One of the run's own observables (docs/output.md, "observables/"): one [R] series each.
struct RunObservable {
  const char* name;
  ValueType type;
  const char* unit;
};
/// The run's own observables, in the order of their groups' creation. The first one's step
/// and time are those of every observable (hard links). H5mdWriter::append_observables takes
/// the integer ones' values, then the real ones', in this order.
inline constexpr RunObservable kRunObservables[] = {
    {"n_contacts", ValueType::int64, unit::kNone},
    {"n_active", ValueType::int64, unit::kNone},
    {"sweeps", ValueType::int64, unit::kNone},
    {"converged", ValueType::uint8, unit::kNone},
    {"crit_sum_n", ValueType::float64, unit::kNone},
    {"crit_quad", ValueType::float64, unit::kNone},
    {"residual", ValueType::float64, unit::kNone},
    {"kinetic_energy", ValueType::float64, unit::kEnergy},
    {"bonds_intact", ValueType::int64, unit::kNone},
    {"bonds_broken_tension", ValueType::int64, unit::kNone},
    {"bonds_broken_sliding", ValueType::int64, unit::kNone},
    {"bonds_broken_rolling", ValueType::int64, unit::kNone},
    {"links", ValueType::int64, unit::kNone},
    {"max_penetration", ValueType::float64, unit::kMetre},
    {"not_converged_steps", ValueType::int64, unit::kNone},
    {"guard_extended_steps", ValueType::int64, unit::kNone},
    {"wall_seconds", ValueType::float64, unit::kSecond},
};
/// The observable whose step and time every observable shares (the first one).
inline constexpr const char* kFirstObservable = kRunObservables[0].name;
/// How many of the run's observables have integer (int64 or uint8) values, and real ones.
constexpr std::size_t count_run_observables(bool integer) {
  std::size_t n = 0;
  for (const RunObservable& o : kRunObservables)
    if ((o.type != ValueType::float64) == integer) ++n;
  return n;
}

// ---- summary/ -----------------------------------------------------------------------------
inline constexpr char kSummary[] = "summary";
/// summary/<protocol>: the protocol's end-of-run attributes.
inline std::string summary_group(const std::string& protocol) {
  return std::string(kSummary) + "/" + protocol;
}

// ---- parameters/ --------------------------------------------------------------------------
inline constexpr char kParameters[] = "parameters";
inline constexpr char kScene[] = "parameters/scene";  ///< scalar string: the resolved scene
/// Attributes of parameters/.
inline constexpr char kSceneFileAttribute[] = "scene_file";
inline constexpr char kCommandLineAttribute[] = "command_line";
inline constexpr char kKernelAttribute[] = "kernel";
inline constexpr char kDtAttribute[] = "dt";
inline constexpr char kMaterialsAttribute[] = "materials";   ///< string [n]
inline constexpr char kWallNamesAttribute[] = "wall_names";  ///< string [n]
/// parameters/build: attributes version, git_hash, build_type, compiler, have_petsc.
inline constexpr char kBuild[] = "parameters/build";
inline constexpr char kGitHashAttribute[] = "git_hash";
inline constexpr char kBuildTypeAttribute[] = "build_type";
inline constexpr char kCompilerAttribute[] = "compiler";
inline constexpr char kHavePetscAttribute[] = "have_petsc";
/// parameters/walls/<wall>: attributes shape, material (int64), normal (lines); dataset
/// points [m, 2], the wall's points at its initial position.
inline constexpr char kWallGeometry[] = "parameters/walls";
inline std::string wall_geometry(const std::string& wall) {
  return std::string(kWallGeometry) + "/" + wall;
}
inline constexpr char kShapeAttribute[] = "shape";
inline constexpr char kWallMaterialAttribute[] = "material";
inline constexpr char kNormalAttribute[] = "normal";
inline constexpr char kWallPoints[] = "points";

// ---- xdmf/ (what the XDMF companion reads) ------------------------------------------------
inline constexpr char kXdmf[] = "xdmf";
inline constexpr char kXdmfFrames[] = "xdmf/frames";
/// xdmf/frames/NNNNNN: the views of particle frame `f`.
inline std::string xdmf_frame(std::int64_t f) {
  return std::string(kXdmfFrames) + "/" + index_name(f);
}
/// xdmf/frames/NNNNNN/<view>.
inline std::string xdmf_view(std::int64_t f, const std::string& view) {
  return xdmf_frame(f) + "/" + view;
}
/// The name of frame f's grid in the XDMF companion: frame_NNNNNN.
inline std::string xdmf_grid_name(std::int64_t f) {
  return "frame_" + index_name(f);
}
/// One array of the XDMF companion that changes from frame to frame: the virtual dataset
/// xdmf/frames/<frame>/<name> onto the frame's row of particles/disks/<series>/value.
struct XdmfView {
  const char* name;    ///< the view's name and the XDMF attribute's
  const char* series;  ///< particles/disks/<series>/value, [F, N, width]
  int width;           ///< 1: the series is [F, N]; 2: [F, N, 2]
  int column;          ///< the view is column `column` ([N]), or -1: the whole row
  const char* unit;
};
/// The views of the disks' own series (a protocol's per-disk fields follow them, each a
/// [F, N] series and a view of its name). The first is the grid's geometry.
inline constexpr XdmfView kXdmfViews[] = {
    {kPosition, kPosition, 2, -1, unit::kMetre},     {"vx", kVelocity, 2, 0, unit::kMetrePerSecond},
    {"vy", kVelocity, 2, 1, unit::kMetrePerSecond},  {kAngle, kAngle, 1, -1, unit::kRadian},
    {kOmega, kOmega, 1, -1, unit::kRadianPerSecond},
};

}  // namespace talus::io::layout
