// Background work yields to the UI thread: the camera renderer, the detector, the calibration
// worker and the tasks run at a lower scheduling priority (nice), so on a busy 2-core machine
// the frame loop gets the CPU first and the UI keeps its frame rate. The serial clients keep
// the normal priority (the jog heartbeat and real-time commands are timed).
#pragma once

namespace anthesis::gui {

// Lowers the calling thread's priority (Linux: per-thread nice); no effect where unsupported.
void LowerThisThreadPriority();

}  // namespace anthesis::gui
