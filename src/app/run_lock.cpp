#include "run_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <sstream>

namespace talus::app {

namespace {

std::string this_host() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "?";
  return name;
}

std::string read_all(int fd) {
  std::string out;
  char buf[512];
  off_t at = 0;
  for (ssize_t n; (n = ::pread(fd, buf, sizeof buf, at)) > 0 && out.size() < 4096; at += n)
    out.append(buf, static_cast<std::size_t>(n));
  return out;
}

/// What a lock file says: "pid N" and "host H" lines (pid -1 / host "" when missing).
struct Holder {
  long pid = -1;
  std::string host;
  std::string describe() const {
    std::ostringstream os;
    os << "pid " << (pid > 0 ? std::to_string(pid) : std::string("?")) << " on host "
       << (host.empty() ? std::string("?") : host);
    return os.str();
  }
};

Holder parse(const std::string& text) {
  Holder h;
  std::istringstream in(text);
  std::string key;
  while (in >> key) {
    if (key == "pid")
      in >> h.pid;
    else if (key == "host")
      in >> h.host;
    if (!in) break;
  }
  return h;
}

std::string folder_of(const std::string& output) {
  const std::string f = std::filesystem::path(output).parent_path().string();
  return f.empty() ? "." : f;
}

}  // namespace

RunLock::~RunLock() {
  release();
}

void RunLock::release() {
  if (fd_ < 0) return;
  // Unlinked before the flock is dropped: a run that opened the file meanwhile finds it gone
  // (acquire compares the inodes) and starts again on a new one.
  ::unlink(path_.c_str());
  ::close(fd_);
  fd_ = -1;
}

std::string RunLock::acquire(const std::string& output, std::string& warning) {
  warning.clear();
  release();
  const std::string path = output + ".lock", folder = folder_of(output), host = this_host();
  for (int attempt = 0; attempt < 10; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return "cannot create the lock file " + path + ": " + std::strerror(errno);
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const Holder h = parse(read_all(fd));
      ::close(fd);
      if (err != EWOULDBLOCK) return "cannot lock " + path + ": " + std::strerror(err);
      return "output folder " + folder + " is in use by another talus run (" + h.describe() +
             ", lock file " + path +
             "): this run is refused and wrote nothing; wait for that run to end or choose "
             "another folder with -o";
    }
    // Released (removed) by its run between our open and flock: a lock on a removed file.
    struct stat here {};
    struct stat named {};
    if (::fstat(fd, &here) != 0 || ::stat(path.c_str(), &named) != 0 ||
        here.st_ino != named.st_ino || here.st_dev != named.st_dev) {
      ::close(fd);
      continue;
    }
    const std::string text = read_all(fd);
    if (text.find_first_not_of(" \t\n") != std::string::npos) {
      // Left by a run that ended without releasing it (killed, crashed), or held from a host
      // whose locks this one may not see. On this host the flock decides: its holder is gone,
      // even when its pid still exists (a process being torn down after an MPI abort, a
      // zombie, or the pid reused).
      const Holder h = parse(text);
      if (h.host != host || h.pid <= 0) {
        ::close(fd);
        return "output folder " + folder + " is locked by another talus run (" + h.describe() +
               ", lock file " + path +
               "), which this host cannot check: this run is refused and wrote nothing; if that "
               "run is no longer running, remove " +
               path + " and start again, or choose another folder with -o";
      }
      const bool exists = ::kill(static_cast<pid_t>(h.pid), 0) == 0 || errno == EPERM;
      warning = "taking over the stale lock " + path + " of " + h.describe() +
                (exists ? ", which no longer holds it" : ", which is no longer running") +
                " (a run into " + folder + " ended without releasing it: killed or crashed)";
    }
    std::ostringstream os;
    os << "pid " << ::getpid() << "\nhost " << host << "\n";
    const std::string mine = os.str();
    if (::ftruncate(fd, 0) != 0 ||
        ::pwrite(fd, mine.data(), mine.size(), 0) != static_cast<ssize_t>(mine.size())) {
      const int err = errno;
      ::unlink(path.c_str());
      ::close(fd);
      return "cannot write the lock file " + path + ": " + std::strerror(err);
    }
    fd_ = fd;
    path_ = path;
    return "";
  }
  return "cannot take the lock " + path + ": it was replaced again and again";
}

}  // namespace talus::app
