#include "talus/protocols/prepared_sample.hpp"

#include "protocol_util.hpp"

#include "talus/core/error.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/scenes/build.hpp"

namespace talus::protocols {

LoadedSample load_prepared_sample(const scenes::SceneSpec& spec, bool periodic,
                                  const std::string& wrong_kind, int rank, int n_ranks) {
  LoadedSample out;
  out.sample = prep::read_sample(spec.sample.file);
  const prep::PreparedSample& sample = out.sample;
  const std::string wanted = io::sample_section_toml(spec.sample);
  detail::require_same_preparation(sample.preparation, wanted, spec.source_file, spec.sample.line,
                                   "sample", spec.sample.file);
  if (sample.periodic != periodic)
    throw InputError(
        {Diagnostic{spec.source_file, spec.sample.line, "sample.periodic", wrong_kind}});
  out.material =
      scenes::material_index(spec, spec.sample.material, spec.sample.line, "sample.material");
  out.wall_material = scenes::material_index(spec, spec.sample.wall_material, spec.sample.line,
                                             "sample.wall_material");
  detail::SampleDisks sd = detail::distribute_disks(sample.position, sample.radius, sample.density,
                                                    out.material, rank, n_ranks);
  out.disks = std::move(sd.disks);
  out.area = sd.area;
  out.mean_d = sd.mean_d;
  out.r_min = sd.r_min;
  return out;
}

}  // namespace talus::protocols
