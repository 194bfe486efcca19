// Non-standard baud rates (e.g. 250000 for some GRBL builds) through Linux's termios2/BOTHER.
// Kept in its own file: <asm/termbits.h> cannot be included together with <termios.h>.
#pragma once

#include "calibration/base/expected.h"

namespace anthesis::robot::internal {

// Sets input and output speed of an open tty to `baud` bits/s exactly; kUnsupported if the
// driver refuses.
Status SetCustomBaud(int fd, int baud);

}  // namespace anthesis::robot::internal
