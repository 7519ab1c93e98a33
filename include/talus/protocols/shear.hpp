// The simple shear test of thesis chapter 4 on a periodic prepared sample
// (docs/model.md "Simple shear test"; scene keys in docs/input.md).
//
// The sample of a periodic [sample] (deposition and relaxation under the top wall, periodic
// along x) between a fixed bottom line wall and a top line wall; the top wall feels a
// constant vertical force sigma L (L the period) and moves horizontally at a speed ramped
// from 0 to v over ramp_time, until the cumulated shear strain gamma = int v_top / H dt
// reaches `gamma`. Observables every step: the wall stresses tau = F_x / L and
// sigma = F_y / L (from the reaction of the top wall), their ratio, H, the volume L H, the
// packing fraction, gamma, the shear rate and the inertial number. At the end: the
// critical-state averages of mu_wall, nu and I over the last part of gamma with standard
// errors from block averages.
#pragma once

#include "talus/protocols/biaxial.hpp"

namespace talus::protocols {

/// `talus run` with [shear]: reads the periodic prepared sample and builds the test.
ProtocolRun make_shear(const scenes::SceneSpec& spec, int rank, int n_ranks);

/// A mean and its standard error from block averages: the series is cut into `blocks`
/// consecutive blocks, the standard error is the standard deviation of the block means over
/// sqrt(blocks) (rows are correlated in time; blocks longer than the correlation make the
/// block means independent). NaN error with fewer than 2 blocks.
struct BlockMean {
  Real mean = 0, error = 0;
  std::int64_t rows = 0;
};
BlockMean block_mean(const std::vector<Real>& values, int blocks = 10);

}  // namespace talus::protocols
