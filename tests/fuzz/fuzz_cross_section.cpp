// Fuzz target: the cross-section reader (GeoJSON, nlohmann/json and Boost.Geometry), and the
// layers' outline that the slope preparation asks of a valid section.
#include "fuzz_input.hpp"
#include "talus/core/error.hpp"
#include "talus/geology/cross_section.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto section =
        talus::geology::parse_cross_section(talus::fuzz::text(data, size), "fuzz.geojson");
    (void)section.layers_outline();
  } catch (const talus::InputError&) {
  }
  return 0;
}
