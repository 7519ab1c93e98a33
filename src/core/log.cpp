#include "talus/core/log.hpp"

#include <atomic>
#include <cstdio>

namespace talus::log {
namespace {
int g_rank = 0;
int g_size = 1;
Level g_level = Level::info;
std::atomic<long> g_warnings{0};
}  // namespace

void set_rank(int rank, int size) {
  g_rank = rank;
  g_size = size;
}
void set_level(Level l) {
  g_level = l;
}
Level level() {
  return g_level;
}
int rank() {
  return g_rank;
}
long warning_count() {
  return g_warnings.load();
}

void global_warning(const std::string& message) {
  if (g_rank == 0) {
    write(Level::warning, message);
  } else {
    ++g_warnings;
  }
}

void write(Level l, const std::string& message) {
  if (l == Level::warning) ++g_warnings;
  if (l < g_level) return;
  if (l <= Level::info && g_rank != 0) return;
  const char* tag = l == Level::debug     ? "debug"
                    : l == Level::info    ? "talus"
                    : l == Level::warning ? "warning"
                                          : "error";
  if (g_size > 1 && l >= Level::warning)
    std::fprintf(stderr, "%s [rank %d]: %s\n", tag, g_rank, message.c_str());
  else
    std::fprintf(stderr, "%s: %s\n", tag, message.c_str());
  std::fflush(stderr);
}

}  // namespace talus::log
