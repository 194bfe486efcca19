#include "robot/sim/pty.h"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace anthesis::robot::sim {

Status ReplaceSymlink(const std::string& link, const std::string& target) {
  struct stat st {};
  if (::lstat(link.c_str(), &st) == 0) {
    if (!S_ISLNK(st.st_mode)) {
      return MakeError(ErrorCode::kFailedPrecondition, link + ": exists and is not a symlink; not replacing it");
    }
  }
  const std::string temp = link + ".tmp" + std::to_string(::getpid());
  ::unlink(temp.c_str());
  if (::symlink(target.c_str(), temp.c_str()) != 0) {
    return MakeError(ErrorCode::kIoError, link + ": cannot create symlink: " + std::strerror(errno));
  }
  if (::rename(temp.c_str(), link.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    return MakeError(ErrorCode::kIoError, link + ": cannot place symlink: " + std::strerror(err));
  }
  return Status::Ok();
}

Expected<std::unique_ptr<PseudoTerminal>> PseudoTerminal::Open(const std::string& link_path) {
  int master = -1;
  int slave = -1;
  if (::openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) {
    return MakeError(ErrorCode::kIoError, std::string("openpty failed: ") + std::strerror(errno));
  }
  std::unique_ptr<PseudoTerminal> pty(new PseudoTerminal());
  pty->master_fd_ = master;
  char name[256] = {};
  if (::ttyname_r(slave, name, sizeof(name)) != 0) {
    ::close(slave);
    return MakeError(ErrorCode::kIoError, "cannot name the pty slave");
  }
  pty->slave_path_ = name;
  termios tio{};
  if (::tcgetattr(slave, &tio) == 0) {
    ::cfmakeraw(&tio);
    ::tcsetattr(slave, TCSANOW, &tio);
  }
  // Our copy of the slave is closed: the master then sees POLLHUP while no client is attached.
  ::close(slave);
  ::fcntl(master, F_SETFL, ::fcntl(master, F_GETFL) | O_NONBLOCK);
  ::fcntl(master, F_SETFD, FD_CLOEXEC);
  if (!link_path.empty()) {
    const Status linked = ReplaceSymlink(link_path, pty->slave_path_);
    if (!linked.ok()) return linked.error();
    pty->link_path_ = link_path;
  }
  return pty;
}

PseudoTerminal::~PseudoTerminal() {
  if (master_fd_ >= 0) ::close(master_fd_);
  if (!link_path_.empty()) {
    char target[256] = {};
    const ssize_t n = ::readlink(link_path_.c_str(), target, sizeof(target) - 1);
    // Remove the link only if it still points at our slave (a newer pty may own it).
    if (n > 0 && slave_path_ == std::string(target, static_cast<size_t>(n))) ::unlink(link_path_.c_str());
  }
}

bool PseudoTerminal::SlaveConnected() const {
  pollfd p{master_fd_, POLLIN, 0};
  if (::poll(&p, 1, 0) < 0) return false;
  return (p.revents & POLLHUP) == 0;
}

}  // namespace anthesis::robot::sim
