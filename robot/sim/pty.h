// A pseudo-terminal pair for the simulated controllers: the emulator keeps the master side;
// the GRBL client opens the slave path (/dev/pts/N) like any serial port. The slave is set to
// raw mode at creation so the first open sees a clean 8-bit line. Optionally a symlink (the
// `--pty-link` path) points at the slave; it is replaced when the pty is re-created (after a
// simulated unplug) and removed on destruction.
#pragma once

#include <memory>
#include <string>

#include "calibration/base/expected.h"

namespace anthesis::robot::sim {

class PseudoTerminal {
 public:
  static Expected<std::unique_ptr<PseudoTerminal>> Open(const std::string& link_path = "");
  ~PseudoTerminal();
  PseudoTerminal(const PseudoTerminal&) = delete;
  PseudoTerminal& operator=(const PseudoTerminal&) = delete;

  int master_fd() const { return master_fd_; }
  const std::string& slave_path() const { return slave_path_; }
  const std::string& link_path() const { return link_path_; }
  // True while some process has the slave side open.
  bool SlaveConnected() const;

 private:
  PseudoTerminal() = default;
  int master_fd_ = -1;
  std::string slave_path_;
  std::string link_path_;
};

// Points `link` at `target`, replacing an existing symlink (never a regular file).
Status ReplaceSymlink(const std::string& link, const std::string& target);

}  // namespace anthesis::robot::sim
