#include "talus/protocols/registry.hpp"

#include "talus/core/error.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/protocols/biaxial.hpp"
#include "talus/protocols/landslide.hpp"
#include "talus/protocols/preparation.hpp"
#include "talus/protocols/shear.hpp"
#include "talus/protocols/slope.hpp"

namespace talus::protocols {

const std::vector<ProtocolEntry>& protocol_table() {
  // A new protocol: its include above and one row here; nothing else names it.
  // [sample] first: the tests on a prepared sample read it (it is written first, too).
  static const std::vector<ProtocolEntry> table = {
      {"sample", read_sample_section, make_preparation, true, sample_product, "sample.file"},
      {"biaxial", read_biaxial_section, make_biaxial},
      {"shear", read_shear_section, make_shear},
      {"slope", read_slope_section, make_slope, true, slope_product, "slope.file"},
      {"landslide", read_landslide_section, make_landslide},
  };
  return table;
}

std::vector<io::SceneSection> scene_sections() {
  std::vector<io::SceneSection> out;
  for (const ProtocolEntry& e : protocol_table()) out.push_back({e.section, e.preparation, e.read});
  return out;
}

scenes::SceneSpec read_scene(const std::string& path, const std::vector<std::string>& overrides) {
  return io::read_scene(path, overrides, scene_sections());
}

scenes::SceneSpec read_scene_string(const std::string& text, const std::string& name,
                                    const std::vector<std::string>& overrides) {
  return io::read_scene_string(text, name, overrides, scene_sections());
}

namespace {

/// The registered entry whose section the scene has, of one kind, or nullptr.
const ProtocolEntry* entry_of(const scenes::SceneSpec& scene, bool preparation) {
  for (const ProtocolEntry& e : protocol_table())
    if (e.preparation == preparation)
      for (const auto& section : scene.protocol_sections)
        if (section->name == e.section) return &e;
  return nullptr;
}

/// "[biaxial], [shear] or [landslide]": the sections of one kind.
std::string section_list(bool preparation) {
  std::vector<std::string> names;
  for (const ProtocolEntry& e : protocol_table())
    if (e.preparation == preparation) names.push_back(e.section);
  std::string out;
  for (std::size_t k = 0; k < names.size(); ++k)
    out += std::string(k == 0 ? "" : k + 1 == names.size() ? " or " : ", ") + "[" + names[k] + "]";
  return out;
}

}  // namespace

std::string preparation_product(const scenes::SceneSpec& scene) {
  if (const ProtocolEntry* e = entry_of(scene, true)) return e->product ? e->product(scene) : "";
  return "";
}

std::string preparation_product_key(const scenes::SceneSpec& scene) {
  const ProtocolEntry* e = entry_of(scene, true);
  return e && e->product_key ? e->product_key : "";
}

bool has_test(const scenes::SceneSpec& scene) {
  return entry_of(scene, false) != nullptr;
}

ProtocolRun make_protocol_run(const scenes::SceneSpec& scene, bool prepare, int rank, int n_ranks) {
  const ProtocolEntry* preparation = entry_of(scene, true);
  if (prepare) {
    if (preparation) return preparation->make(scene, rank, n_ranks);
    throw InputError({Diagnostic{scene.source_file, 0, "",
                                 "no preparation section (" + section_list(true) +
                                     "): `talus prepare` has nothing to make"}});
  }
  if (const ProtocolEntry* test = entry_of(scene, false)) return test->make(scene, rank, n_ranks);
  if (preparation) {
    const std::string name = preparation->section;
    int line = 0;
    for (const auto& section : scene.protocol_sections)
      if (section->name == name) line = section->line;
    throw InputError({Diagnostic{scene.source_file, line, name,
                                 "a [" + name +
                                     "] alone is made with `talus prepare`; `talus run` "
                                     "needs a test section (" +
                                     section_list(false) + ")"}});
  }
  ProtocolRun run;
  run.plan = scenes::build_run(scene, rank, n_ranks);
  return run;
}

}  // namespace talus::protocols
