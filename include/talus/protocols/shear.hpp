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

#include <cstdint>
#include <memory>
#include <vector>

#include "talus/io/scene_section.hpp"
#include "talus/protocols/protocol.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// The simple shear test of thesis chapter 4 on a periodic prepared sample.
struct ShearSpec final : scenes::ProtocolSection {
  bool enabled = false;  ///< true when the scene has [shear]
  Real pressure = 0;     ///< N/m^2 (N/m in 2D): sigma, the vertical stress on the top wall
  Real velocity = 0.2;   ///< m/s: horizontal speed of the top wall after the ramp
  Real ramp_time = 0.1;  ///< s: the speed grows linearly from 0 over this time
  Real gamma = 5.0;      ///< the test ends when the cumulated shear strain reaches this
  Real top_mass = 0;     ///< kg/m; 0: the mass of one layer of disks along the top wall
  /// Critical-state window: fractions of the final gamma (default: the last 60 %).
  Real critical_from = 0.4, critical_to = 1.0;
  int blocks = 10;                   ///< blocks of the standard errors
  std::int64_t analysis_every = 10;  ///< steps between on-the-fly contact analyses
  std::string summary;               ///< summary JSON name ("": <stem>.summary.json)

  std::string resolved_toml() const override;
};

/// Reads and validates [shear] (registered in protocols/registry.cpp).
std::shared_ptr<scenes::ProtocolSection> read_shear_section(io::SectionReader& r,
                                                            const scenes::SceneSpec& scene);
/// The scene's [shear], or defaults (enabled = false) when it has none.
const ShearSpec& shear_spec(const scenes::SceneSpec& scene);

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
