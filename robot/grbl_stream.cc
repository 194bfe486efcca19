#include "robot/grbl_stream.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>

namespace anthesis::robot::grbl {

const char* LineOutcomeName(LineOutcome outcome) {
  switch (outcome) {
    case LineOutcome::kOk: return "ok";
    case LineOutcome::kError: return "error";
    case LineOutcome::kNotSent: return "not sent";
    case LineOutcome::kUnconfirmed: return "unconfirmed";
    case LineOutcome::kReplyLost: return "reply lost";
  }
  return "unknown";
}

bool NeedsExclusiveSend(const std::string& line) {
  if (line.empty() || line[0] != '$') {
    // G10 L2/L20 and G28.1/G30.1 write EEPROM (coordinate data) on GRBL.
    return line.find("G10") != std::string::npos || line.find("G28.1") != std::string::npos ||
           line.find("G30.1") != std::string::npos;
  }
  if (line.rfind("$J=", 0) == 0) return false;  // jogs stream like G-code
  // `$$`, `$#`, `$G`, `$I`, `$N` only print; everything else (settings writes, $H, $X, $C,
  // $RST, $SLP, $N0=...) changes the controller and goes alone.
  return !(line == "$$" || line == "$#" || line == "$G" || line == "$I" || line == "$N" || line == "$");
}

bool IsSynchronising(const std::string& line) {
  if (line.empty()) return false;
  if (line[0] == '$') return line.rfind("$J=", 0) != 0;
  // G4 dwell and the accessory M-codes wait for the planner to empty in GRBL.
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    const char c = line[i];
    if (c != 'M' && c != 'G') continue;
    size_t j = i + 1;
    std::string number;
    while (j < line.size() && (std::isdigit(static_cast<unsigned char>(line[j])) || line[j] == '.')) {
      number.push_back(line[j++]);
    }
    if (number.empty()) continue;
    const double v = std::strtod(number.c_str(), nullptr);
    if (c == 'G' && v == 4.0) return true;
    if (c == 'M' && (v == 0 || v == 1 || v == 2 || v == 30 || (v >= 3 && v <= 9) || (v >= 62 && v <= 65))) {
      return true;
    }
  }
  return false;
}

Expected<uint64_t> StreamAccounting::Enqueue(StreamLine line) {
  if (line.bytes() > capacity()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "line of " + std::to_string(line.bytes()) + " bytes cannot fit the controller's " +
                         std::to_string(rx_buffer_bytes_) + "-byte receive buffer");
  }
  line.id = next_id_++;
  const uint64_t id = line.id;
  queued_.push_back(std::move(line));
  return id;
}

std::optional<StreamLine> StreamAccounting::TakeSendable() {
  if (queued_.empty()) return std::nullopt;
  if (!in_flight_.empty() && in_flight_.back().exclusive) return std::nullopt;
  StreamLine& next = queued_.front();
  if (next.exclusive && !in_flight_.empty()) return std::nullopt;
  if (in_flight_bytes_ + next.bytes() > capacity()) return std::nullopt;
  StreamLine line = std::move(next);
  queued_.pop_front();
  in_flight_bytes_ += line.bytes();
  max_in_flight_bytes_ = std::max(max_in_flight_bytes_, in_flight_bytes_);
  in_flight_.push_back(line);
  return line;
}

Expected<CompletedLine> StreamAccounting::OnAnswer(bool ok, int error_code) {
  if (in_flight_.empty()) {
    return MakeError(ErrorCode::kFailedPrecondition,
                     std::string("controller answered '") + (ok ? "ok" : "error:" + std::to_string(error_code)) +
                         "' with no line in flight");
  }
  CompletedLine done;
  done.line = std::move(in_flight_.front());
  in_flight_.pop_front();
  in_flight_bytes_ -= done.line.bytes();
  done.outcome = ok ? LineOutcome::kOk : LineOutcome::kError;
  done.error_code = ok ? 0 : error_code;
  return done;
}

std::optional<CompletedLine> StreamAccounting::PresumeOldestDone() {
  if (in_flight_.empty()) return std::nullopt;
  CompletedLine done;
  done.line = std::move(in_flight_.front());
  in_flight_.pop_front();
  in_flight_bytes_ -= done.line.bytes();
  done.outcome = LineOutcome::kReplyLost;
  return done;
}

std::vector<CompletedLine> StreamAccounting::DropAll() {
  std::vector<CompletedLine> dropped;
  for (auto& line : in_flight_) dropped.push_back({std::move(line), LineOutcome::kUnconfirmed, 0});
  for (auto& line : queued_) dropped.push_back({std::move(line), LineOutcome::kNotSent, 0});
  in_flight_.clear();
  queued_.clear();
  in_flight_bytes_ = 0;
  return dropped;
}

std::vector<CompletedLine> StreamAccounting::DropQueued(uint64_t owner) {
  std::vector<CompletedLine> dropped;
  std::deque<StreamLine> kept;
  for (auto& line : queued_) {
    if (owner == 0 || line.owner == owner) {
      dropped.push_back({std::move(line), LineOutcome::kNotSent, 0});
    } else {
      kept.push_back(std::move(line));
    }
  }
  queued_.swap(kept);
  return dropped;
}

}  // namespace anthesis::robot::grbl
