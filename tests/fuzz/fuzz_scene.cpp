// Fuzz target: the scene reader (TOML), with every protocol's section, as `talus run` and
// `talus check` read a scene.
#include "fuzz_input.hpp"
#include "talus/core/error.hpp"
#include "talus/protocols/registry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)talus::protocols::read_scene_string(talus::fuzz::text(data, size), "fuzz.toml");
  } catch (const talus::InputError&) {
  }
  return 0;
}
