// The preparation of a prepared sample (`talus prepare` with [sample]; docs/model.md "Sample
// preparation"; keys in docs/input.md): geometric deposition of the [sample] disks between two
// lateral walls (prep/deposition.hpp), a top wall fixed at the top of the deposit, then a
// relaxation with frictionless, cohesionless contacts under a force p H on the right wall
// until static (rms disk speed and wall speed below static_velocity * sqrt(p / rho) for
// static_steps consecutive steps); then the membrane chains along both lateral walls are
// selected (prep/membrane.hpp), and the sample is written (prep/sample_file.hpp) with its
// packing fraction and coordination number. A periodic [sample] (the simple shear test) has a
// floor and a top wall pushed down instead, and no membranes. The tests load it with
// protocols/prepared_sample.hpp.
#pragma once

#include "talus/protocols/protocol.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// `talus prepare`: deposition and relaxation of spec.sample; writes the sample file at the
/// end. Every rank deposits the same sample (deterministic) and keeps its share of the disks.
ProtocolRun make_preparation(const scenes::SceneSpec& spec, int rank, int n_ranks);

}  // namespace talus::protocols
