// Character-counting flow control for GRBL's serial receive buffer (GRBL 1.1 "Interface":
// streaming protocol). Lines are sent as long as the bytes of every line sent but not yet
// answered (`ok` / `error:N`), newline included, fit in the controller's RX buffer; each answer
// frees the oldest line. So the buffer is kept full and motion does not stutter, without ever
// overflowing it (GRBL silently drops bytes that do not fit).
//
// Some lines must travel alone (EEPROM writes stop GRBL's serial interrupt; `$H`, `$C`, `$X`
// change the state): they wait for the buffer to drain and nothing follows them until answered.
// Pure bookkeeping, no I/O and no threads: the client owns one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "calibration/base/expected.h"

namespace anthesis::robot::grbl {

struct StreamLine {
  uint64_t id = 0;          // unique, increasing (assigned by Enqueue)
  std::string text;         // prepared line, without the newline
  bool exclusive = false;   // sent only into an empty buffer, and nothing after it until answered
  bool synchronising = false;  // its `ok` means executed (G4, M-codes, $ commands), not just planned
  uint64_t owner = 0;       // who asked (a command, or a program) — opaque to the accounting
  int64_t index = -1;       // the line's index in its program (-1 for a single command)
  size_t bytes() const { return text.size() + 1; }
};

enum class LineOutcome {
  kOk,           // `ok`
  kError,        // `error:N`
  kNotSent,      // dropped from the queue (reset, alarm, disconnect, cancel) before sending
  kUnconfirmed,  // sent, then the answer never came (reset or disconnect): may or may not have run
  kReplyLost,    // the controller went idle with the line long processed but its `ok` was lost
};
const char* LineOutcomeName(LineOutcome outcome);

struct CompletedLine {
  StreamLine line;
  LineOutcome outcome = LineOutcome::kOk;
  int error_code = 0;
};

// Lines that stay in their place: `$` commands that write EEPROM or change the machine state.
bool NeedsExclusiveSend(const std::string& prepared_line);
// Lines whose `ok` comes only after they have executed (GRBL synchronises before them).
bool IsSynchronising(const std::string& prepared_line);

class StreamAccounting {
 public:
  explicit StreamAccounting(size_t rx_buffer_bytes = 128) : rx_buffer_bytes_(rx_buffer_bytes) {}

  // The controller's RX buffer size ([OPT:] reports it); GRBL holds one byte less than its size.
  void set_rx_buffer_bytes(size_t bytes) { rx_buffer_bytes_ = bytes; }
  size_t rx_buffer_bytes() const { return rx_buffer_bytes_; }
  size_t capacity() const { return rx_buffer_bytes_ > 0 ? rx_buffer_bytes_ - 1 : 0; }

  // Queues a line; returns its id. A line longer than the buffer can never be sent: kInvalidArgument.
  Expected<uint64_t> Enqueue(StreamLine line);
  // The next line that may be sent now (moved to the in-flight list), or nothing.
  std::optional<StreamLine> TakeSendable();
  // `ok` (error_code 0) or `error:N` arrived: completes the oldest line in flight.
  // kFailedPrecondition when nothing is in flight (an unexpected answer).
  Expected<CompletedLine> OnAnswer(bool ok, int error_code);
  // Completes the oldest in-flight line as kReplyLost.
  std::optional<CompletedLine> PresumeOldestDone();

  // A reset or disconnect: in-flight lines become kUnconfirmed, queued ones kNotSent.
  std::vector<CompletedLine> DropAll();
  // Drops queued (unsent) lines of one owner, or of everyone with owner 0.
  std::vector<CompletedLine> DropQueued(uint64_t owner = 0);

  size_t in_flight_bytes() const { return in_flight_bytes_; }
  size_t in_flight_count() const { return in_flight_.size(); }
  size_t queued_count() const { return queued_.size(); }
  bool idle() const { return in_flight_.empty() && queued_.empty(); }
  const std::deque<StreamLine>& in_flight() const { return in_flight_; }
  const std::deque<StreamLine>& queued() const { return queued_; }
  size_t max_in_flight_bytes() const { return max_in_flight_bytes_; }  // high-water mark

 private:
  size_t rx_buffer_bytes_;
  std::deque<StreamLine> queued_;
  std::deque<StreamLine> in_flight_;
  size_t in_flight_bytes_ = 0;
  size_t max_in_flight_bytes_ = 0;
  uint64_t next_id_ = 1;
};

}  // namespace anthesis::robot::grbl
