#include "gui/app/thread_priority.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace anthesis::gui {

namespace {
constexpr int kBackgroundNice = 4;
}  // namespace

void LowerThisThreadPriority() {
#ifdef __linux__
  // On Linux, PRIO_PROCESS with a thread id sets that thread's nice value only.
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  const int current = getpriority(PRIO_PROCESS, tid);
  if (current < kBackgroundNice) (void)setpriority(PRIO_PROCESS, tid, kBackgroundNice);
#endif
}

}  // namespace anthesis::gui
