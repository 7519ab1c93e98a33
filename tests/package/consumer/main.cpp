// A program outside talus on talus's public headers: prints the version, reads a scene from
// a string and shows that bad input is an InputError naming the key.
#include <cstdio>
#include <string>

#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/io/scene_reader.hpp"

namespace {
const char* const kScene = R"(
title = "consumer"
[[materials]]
name = "grain"
[[laws]]
a = "grain"
b = "grain"
friction = 0.3
[[disks]]
x = 0.0
y = 0.01
radius = 0.005
material = "grain"
[[disks]]
x = 0.02
y = 0.01
radius = 0.005
material = "grain"
)";
}  // namespace

int main() {
  std::printf("talus %s\n", talus::version_string().c_str());
  const std::string good = std::string(kScene) + "[solver]\nsteps = 10\n";
  const auto scene = talus::io::read_scene_string(good, "consumer.toml");
  std::printf("scene '%s': %zu disks\n", scene.title.c_str(), scene.disks.size());
  if (scene.disks.size() != 2) return 1;
  try {
    (void)talus::io::read_scene_string(good + "dt = -1.0\n", "bad.toml");
  } catch (const talus::InputError& e) {
    std::printf("bad scene refused: %s\n", e.diagnostics().front().format().c_str());
    return 0;
  }
  std::printf("bad scene accepted\n");
  return 1;
}
