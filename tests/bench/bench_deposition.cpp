// Benchmark of the geometric deposition (talus::prep::deposit): each disk at its lowest
// reachable resting position. Diameters in [1, 4] m uniform by volume fraction (thesis), box
// 50 <d> wide for 5 000 disks (the thesis sample) and 100 <d> wide for 20 000, <d> = 1.67 m.
// Reports disks per second, candidate positions and validity checks per disk, and the packing
// fraction of the bulk (from 2 d_max above the floor to 2 d_max below the top).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "talus/prep/deposition.hpp"

namespace {

using talus::Real;
using talus::prep::DepositionSpec;

constexpr Real kDMin = 1, kDMax = 4, kMeanD = 1.67;  // m

/// Radii, diameters uniform by volume fraction (density of d ~ 1/d^2), splitmix64 + inverse CDF.
std::vector<Real> radii(std::size_t n, std::uint64_t seed) {
  std::vector<Real> r(n);
  std::uint64_t s = seed;
  for (auto& v : r) {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const Real u = static_cast<Real>(z >> 11) * 0x1.0p-53;
    v = 0.5 / (1 / kDMin - u * (1 / kDMin - 1 / kDMax));
  }
  return r;
}

Real bulk_fraction(const DepositionSpec& s, const talus::prep::DepositionResult& res) {
  const Real a = s.y_floor + 2 * kDMax, b = res.top - 2 * kDMax;
  auto below = [](Real yc, Real r, Real t) {
    const Real u = std::clamp((t - yc) / r, Real(-1), Real(1));
    return r * r * (std::asin(u) + u * std::sqrt(1 - u * u) + 0.5 * talus::kPi);
  };
  Real area = 0;
  for (std::size_t k = 0; k < res.centres.size(); ++k)
    area += below(res.centres[k].y(), s.radii[k], b) - below(res.centres[k].y(), s.radii[k], a);
  return area / ((s.x_max - s.x_min) * (b - a));
}

/// state.range(0): number of disks; state.range(1): box width in mean diameters;
/// state.range(2): 1 for a periodic box.
void BM_Deposit(benchmark::State& state) {
  DepositionSpec spec;
  const auto n = static_cast<std::size_t>(state.range(0));
  spec.x_min = 0;
  spec.x_max = static_cast<Real>(state.range(1)) * kMeanD;
  spec.periodic = state.range(2) != 0;
  spec.radii = radii(n, 3);
  talus::prep::DepositionResult res;
  for (auto _ : state) {
    res = talus::prep::deposit(spec);
    benchmark::DoNotOptimize(res.centres.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["disks_per_s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["candidates_per_disk"] = static_cast<double>(res.candidates) / n;
  state.counters["checks_per_disk"] = static_cast<double>(res.checks) / n;
  state.counters["packing_fraction"] = bulk_fraction(spec, res);
}

BENCHMARK(BM_Deposit)
    ->ArgNames({"disks", "width_d", "periodic"})
    ->Args({5000, 50, 0})
    ->Args({20000, 100, 0})
    ->Args({20000, 100, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
