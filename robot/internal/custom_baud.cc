#include "robot/internal/custom_baud.h"

#include <asm/ioctls.h>
#include <asm/termbits.h>
#include <sys/ioctl.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace anthesis::robot::internal {

Status SetCustomBaud(int fd, int baud) {
  struct termios2 tio {};
  if (::ioctl(fd, TCGETS2, &tio) != 0) {
    return MakeError(ErrorCode::kUnsupported, std::string("cannot read port settings: ") + std::strerror(errno));
  }
  tio.c_cflag &= ~static_cast<tcflag_t>(CBAUD);
  tio.c_cflag |= BOTHER;
  tio.c_cflag &= ~static_cast<tcflag_t>(CBAUD << IBSHIFT);
  tio.c_cflag |= BOTHER << IBSHIFT;
  tio.c_ispeed = static_cast<speed_t>(baud);
  tio.c_ospeed = static_cast<speed_t>(baud);
  if (::ioctl(fd, TCSETS2, &tio) != 0) {
    return MakeError(ErrorCode::kUnsupported, "the driver refuses " + std::to_string(baud) +
                                                  " baud: " + std::strerror(errno));
  }
  return Status::Ok();
}

}  // namespace anthesis::robot::internal
