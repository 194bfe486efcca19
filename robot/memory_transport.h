// An in-memory Transport for parser and streaming unit tests only (integration tests and the
// station use real pseudo-terminals). The test plays the controller: it pushes the bytes the
// controller would send and reads what the client wrote. Thread-safe.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>

#include "robot/transport.h"

namespace anthesis::robot {

class MemoryTransport final : public Transport {
 public:
  // The shared state, so a test keeps a handle after the client took ownership of the transport.
  struct Pipe {
    std::mutex mutex;
    std::condition_variable changed;
    std::string to_client;    // bytes the "controller" sent, not yet read
    std::string from_client;  // bytes the client wrote, not yet taken by the test
    bool disconnected = false;
    size_t writes = 0;        // Write() calls so far
  };

  MemoryTransport() : pipe_(std::make_shared<Pipe>()) {}
  explicit MemoryTransport(std::shared_ptr<Pipe> pipe) : pipe_(std::move(pipe)) {}
  std::shared_ptr<Pipe> pipe() const { return pipe_; }

  Expected<size_t> Read(std::string& out, int timeout_ms) override;
  Status Write(std::string_view bytes, int timeout_ms) override;
  void DiscardInput() override;
  std::string Describe() const override { return "in-memory transport"; }

  // Test side.
  static void Send(Pipe& pipe, std::string_view bytes);
  // Waits up to timeout_ms until the client wrote something containing `needle`; returns
  // everything written so far (and clears it) or an empty string on a timeout.
  static std::string WaitWritten(Pipe& pipe, std::string_view needle, int timeout_ms);
  static std::string TakeWritten(Pipe& pipe);
  static void Disconnect(Pipe& pipe);

 private:
  std::shared_ptr<Pipe> pipe_;
};

}  // namespace anthesis::robot
