#include "robot/memory_transport.h"

#include <chrono>

namespace anthesis::robot {

Expected<size_t> MemoryTransport::Read(std::string& out, int timeout_ms) {
  std::unique_lock lock(pipe_->mutex);
  pipe_->changed.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                          [&] { return !pipe_->to_client.empty() || pipe_->disconnected; });
  if (!pipe_->to_client.empty()) {
    const size_t n = pipe_->to_client.size();
    out += pipe_->to_client;
    pipe_->to_client.clear();
    return n;
  }
  if (pipe_->disconnected) return MakeError(ErrorCode::kIoError, "in-memory transport: disconnected");
  return size_t{0};
}

Status MemoryTransport::Write(std::string_view bytes, int /*timeout_ms*/) {
  std::lock_guard lock(pipe_->mutex);
  if (pipe_->disconnected) return MakeError(ErrorCode::kIoError, "in-memory transport: disconnected");
  pipe_->from_client.append(bytes);
  ++pipe_->writes;
  pipe_->changed.notify_all();
  return Status::Ok();
}

void MemoryTransport::DiscardInput() {
  std::lock_guard lock(pipe_->mutex);
  pipe_->to_client.clear();
}

void MemoryTransport::Send(Pipe& pipe, std::string_view bytes) {
  std::lock_guard lock(pipe.mutex);
  pipe.to_client.append(bytes);
  pipe.changed.notify_all();
}

std::string MemoryTransport::WaitWritten(Pipe& pipe, std::string_view needle, int timeout_ms) {
  std::unique_lock lock(pipe.mutex);
  const bool found = pipe.changed.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
    return pipe.from_client.find(needle) != std::string::npos;
  });
  if (!found) return {};
  std::string out;
  out.swap(pipe.from_client);
  return out;
}

std::string MemoryTransport::TakeWritten(Pipe& pipe) {
  std::lock_guard lock(pipe.mutex);
  std::string out;
  out.swap(pipe.from_client);
  return out;
}

void MemoryTransport::Disconnect(Pipe& pipe) {
  std::lock_guard lock(pipe.mutex);
  pipe.disconnected = true;
  pipe.changed.notify_all();
}

}  // namespace anthesis::robot
