// talus's core module in a project that includes talus with add_subdirectory.
#include <cstdio>

#include "talus/core/build_info.hpp"

int main() {
  std::printf("talus %s (%s)\n", talus::version_string().c_str(), talus::build_type());
  return 0;
}
