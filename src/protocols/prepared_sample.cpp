#include "talus/protocols/prepared_sample.hpp"

#include "protocol_util.hpp"

#include "talus/core/error.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/scenes/build.hpp"

namespace talus::protocols {

LoadedSample load_prepared_sample(const scenes::SceneSpec& spec, bool periodic,
                                  const std::string& wrong_kind, int rank, int n_ranks) {
  LoadedSample out;
  out.sample = prep::read_sample(sample_spec(spec).file);
  const prep::PreparedSample& sample = out.sample;
  const std::string wanted = sample_section_toml(sample_spec(spec));
  detail::require_same_preparation(sample.preparation, wanted, spec.source_file,
                                   sample_spec(spec).line, "sample", sample_spec(spec).file);
  if (sample.periodic != periodic)
    throw InputError(
        {Diagnostic{spec.source_file, sample_spec(spec).line, "sample.periodic", wrong_kind}});
  out.material = scenes::material_index(spec, sample_spec(spec).material, sample_spec(spec).line,
                                        "sample.material");
  out.wall_material = scenes::material_index(spec, sample_spec(spec).wall_material,
                                             sample_spec(spec).line, "sample.wall_material");
  detail::SampleDisks sd = detail::distribute_disks(sample.position, sample.radius, sample.density,
                                                    out.material, rank, n_ranks);
  out.disks = std::move(sd.disks);
  out.area = sd.area;
  out.mean_d = sd.mean_d;
  out.r_min = sd.r_min;
  return out;
}

}  // namespace talus::protocols
