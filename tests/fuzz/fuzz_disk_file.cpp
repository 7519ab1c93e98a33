// Fuzz target: the disk-file reader ([[disk_file]]: 'x y radius [material]' per line), the
// input being the file, read through a fixed scene that names it.
#include "fuzz_input.hpp"
#include "talus/core/error.hpp"
#include "talus/protocols/registry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = talus::fuzz::scratch_file("disks.txt", talus::fuzz::text(data, size));
  const std::string scene =
      "[[materials]]\nname = \"grain\"\n[[materials]]\nname = \"heavy\"\n"
      "[[laws]]\na = \"grain\"\nb = \"grain\"\nfriction = 0.3\n"
      "[[laws]]\na = \"grain\"\nb = \"heavy\"\nfriction = 0.3\n"
      "[[laws]]\na = \"heavy\"\nb = \"heavy\"\nfriction = 0.3\n"
      "[[disk_file]]\npath = \"" +
      path + "\"\nmaterial = \"grain\"\n";
  try {
    (void)talus::protocols::read_scene_string(scene, "fuzz.toml");
  } catch (const talus::InputError&) {
  }
  return 0;
}
