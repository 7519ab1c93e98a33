// The registry of test protocols: one table (src/protocols/registry.cpp) maps a scene section
// to the protocol that reads it and runs it, as LAMMPS's gran_sub_mod_register.cpp does for
// its contact models. To add a protocol: its own file pair (a header declaring its section's
// spec, reader and factory; a source implementing them) and one row of that table
// (docs/architecture.md, "Extension points").
//
// The scene reader (io) knows no protocol: it is handed the table's sections (scene_sections)
// and calls each one's reader with its schema helpers. The run driver (app) knows no protocol
// either: it reads the scene and builds the run here.
#pragma once

#include <string>
#include <vector>

#include "talus/io/scene_section.hpp"
#include "talus/protocols/protocol.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// One protocol selected by a scene section.
struct ProtocolEntry {
  const char* section;  ///< top-level key of the scene ("biaxial")
  /// Reads and validates the section (every problem into the scene's InputError).
  std::shared_ptr<scenes::ProtocolSection> (*read)(io::SectionReader& reader,
                                                   const scenes::SceneSpec& scene);
  /// Builds the run: the simulation and the protocol, this rank's share of the disks. Throws
  /// InputError for a problem found only now (a missing or mismatched prepared sample).
  ProtocolRun (*make)(const scenes::SceneSpec& scene, int rank, int n_ranks);
  /// A preparation (made by `talus prepare`, like [sample]: the landslide's [slope]), not a
  /// test (`talus run`).
  bool preparation = false;
  /// A preparation's product: the file it writes ("" for a test), which `talus prepare` does
  /// not replace without --overwrite.
  std::string (*product)(const scenes::SceneSpec& scene) = nullptr;
  /// The scene key that names the product ("sample.file"), for the messages about it.
  const char* product_key = nullptr;
};

/// The table, in the order the sections are read and written in the resolved scene.
const std::vector<ProtocolEntry>& protocol_table();

/// The table's sections, for io::read_scene.
std::vector<io::SceneSection> scene_sections();

/// io::read_scene / read_scene_string with every registered protocol section.
scenes::SceneSpec read_scene(const std::string& path,
                             const std::vector<std::string>& overrides = {});
scenes::SceneSpec read_scene_string(const std::string& text, const std::string& name,
                                    const std::vector<std::string>& overrides = {});

/// The run of a scene: `talus prepare` (`prepare`) makes its preparation (the protocol of its
/// preparation section, or its [sample] with make_preparation); else the protocol of its test
/// section, or a plain scene (no protocol). InputError for a scene that has nothing to
/// prepare, or a preparation without a test. Every rank calls it alike.
/// The file `talus prepare` of the scene writes (its preparation section's product, or its
/// [sample] file), "" when the scene has no preparation.
std::string preparation_product(const scenes::SceneSpec& scene);
/// The key that names it ("sample.file", "slope.file"), "" when the scene has no preparation.
std::string preparation_product_key(const scenes::SceneSpec& scene);
/// Whether the scene has a test section (else `talus check` checks its preparation).
bool has_test(const scenes::SceneSpec& scene);

ProtocolRun make_protocol_run(const scenes::SceneSpec& scene, bool prepare, int rank, int n_ranks);

}  // namespace talus::protocols
