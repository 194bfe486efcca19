// A byte pipe to a controller. The GRBL client owns one and is the only thread that uses it.
// Implementations: a POSIX serial port or pseudo-terminal (serial_port.h) and an in-memory pipe
// for parser unit tests (memory_transport.h). No OS headers here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "calibration/base/expected.h"

namespace anthesis::robot {

class Transport {
 public:
  virtual ~Transport() = default;

  // Waits up to timeout_ms (0 = poll) for bytes and appends what is available to `out`.
  // Returns the number of bytes read: 0 on a timeout; an kIoError once the other end is gone
  // (unplugged, pty closed): the transport is then dead and must be reopened.
  virtual Expected<size_t> Read(std::string& out, int timeout_ms) = 0;

  // Writes all of `bytes` within timeout_ms, or fails (kTimeout, kIoError). Never partial on success.
  virtual Status Write(std::string_view bytes, int timeout_ms) = 0;

  // Drops bytes received but not yet read (used after a soft reset).
  virtual void DiscardInput() = 0;

  // A short description for messages ("/dev/ttyUSB0 at 115200 baud").
  virtual std::string Describe() const = 0;
};

}  // namespace anthesis::robot
