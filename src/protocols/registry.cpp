#include "talus/protocols/registry.hpp"

#include "talus/core/error.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/protocols/biaxial.hpp"
#include "talus/protocols/preparation.hpp"
#include "talus/protocols/shear.hpp"

namespace talus::protocols {

const std::vector<ProtocolEntry>& protocol_table() {
  // A new protocol: its include above and one row here; nothing else names it.
  static const std::vector<ProtocolEntry> table = {
      {"biaxial", read_biaxial_section, make_biaxial},
      {"shear", read_shear_section, make_shear},
  };
  return table;
}

std::vector<io::SceneSection> scene_sections() {
  std::vector<io::SceneSection> out;
  for (const ProtocolEntry& e : protocol_table()) out.push_back({e.section, e.read});
  return out;
}

scenes::SceneSpec read_scene(const std::string& path, const std::vector<std::string>& overrides) {
  return io::read_scene(path, overrides, scene_sections());
}

scenes::SceneSpec read_scene_string(const std::string& text, const std::string& name,
                                    const std::vector<std::string>& overrides) {
  return io::read_scene_string(text, name, overrides, scene_sections());
}

ProtocolRun make_protocol_run(const scenes::SceneSpec& scene, bool prepare, int rank, int n_ranks) {
  if (prepare) {
    if (!scene.sample.enabled)
      throw InputError({Diagnostic{scene.source_file, 0, "sample",
                                   "no [sample] section: `talus prepare` has nothing to make"}});
    return make_preparation(scene, rank, n_ranks);
  }
  for (const ProtocolEntry& e : protocol_table())
    for (const auto& section : scene.protocol_sections)
      if (section->name == e.section) return e.make(scene, rank, n_ranks);
  if (scene.sample.enabled) {
    std::string names;
    const auto& table = protocol_table();
    for (std::size_t k = 0; k < table.size(); ++k)
      names += std::string(k == 0                  ? ""
                           : k + 1 == table.size() ? " or "
                                                   : ", ") +
               "[" + table[k].section + "]";
    throw InputError({Diagnostic{scene.source_file, scene.sample.line, "sample",
                                 "a [sample] alone is made with `talus prepare`; `talus run` "
                                 "needs a test section (" +
                                     names + ")"}});
  }
  ProtocolRun run;
  run.plan = scenes::build_run(scene, rank, n_ranks);
  return run;
}

}  // namespace talus::protocols
