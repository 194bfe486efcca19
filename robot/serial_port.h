// POSIX serial transport: a tty device or a pseudo-terminal opened in raw mode (8N1, no flow
// control, no echo, no line discipline), exclusive (TIOCEXCL, so a second program cannot open
// the same port and interleave bytes), non-blocking with poll()-based timeouts. Any baud rate
// the driver accepts, including non-standard ones (termios2 / BOTHER on Linux).
#pragma once

#include <memory>
#include <string>

#include "calibration/base/expected.h"
#include "robot/transport.h"

namespace anthesis::robot {

struct SerialOptions {
  int baud = 115200;            // bits per second; non-standard rates allowed where the OS allows
  bool exclusive = true;        // TIOCEXCL after opening
  bool assert_dtr = true;       // many GRBL boards (Arduino) reset when DTR rises: a fresh banner
  int open_timeout_ms = 2000;   // give up opening a device that does not answer
  Status Validate() const;
};

// Opens `path`; clear errors for a missing device, no permission, busy (already open elsewhere)
// and a path that is not a serial device.
Expected<std::unique_ptr<Transport>> OpenSerialPort(const std::string& path,
                                                    const SerialOptions& options = {});

}  // namespace anthesis::robot
