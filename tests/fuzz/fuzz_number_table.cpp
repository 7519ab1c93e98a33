// Fuzz target: the number-table reader (the landslide's accelerogram, t, a_x, a_y).
#include "fuzz_input.hpp"
#include "talus/core/error.hpp"
#include "talus/io/number_table.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = talus::fuzz::scratch_file("table.csv", talus::fuzz::text(data, size));
  try {
    (void)talus::io::read_number_table(path, 3, "fuzz.csv");
  } catch (const talus::InputError&) {
  }
  return 0;
}
