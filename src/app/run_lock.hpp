// The lock a run holds on its output: "<output>.lock" next to the output file, holding the
// pid and host of the run, and an flock(2) on it while the run lasts. Two runs into the same
// output would both write "<output>.tmp" and the final file would mix them: the second is
// refused before it writes anything. The kernel drops the flock when the process ends, however
// it ends (kill -9, a crash, an MPI abort): a lock file left behind is then stale and taken
// over with a warning, but only when it names this host, where the flock is authoritative (a
// lock from another host, on a shared filesystem whose locks may not reach this one, is
// refused with how to remove it).
// No MPI: rank 0 takes the lock and tells the other ranks (run_driver.cpp).
#pragma once

#include <string>

namespace talus::app {

class RunLock {
 public:
  RunLock() = default;
  /// Releases the lock (removes the lock file).
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

  /// Takes the lock of `output` (the run's final file path) by creating or opening
  /// "<output>.lock" (its folder must exist). Returns "" when taken, else a message naming the
  /// folder, the other run's pid and host and what to do. `warning` receives a message when a
  /// stale lock was taken over, else "".
  std::string acquire(const std::string& output, std::string& warning);
  /// Removes the lock file and drops the flock; nothing when not held. Call before a path
  /// that ends the process without destructors (MPI_Abort).
  void release();
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace talus::app
