#include "robot/serial_port.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "robot/internal/custom_baud.h"

namespace anthesis::robot {

Status SerialOptions::Validate() const {
  if (baud < 50 || baud > 4000000) {
    return MakeError(ErrorCode::kInvalidArgument, "baud rate " + std::to_string(baud) + " is out of range 50..4000000");
  }
  if (open_timeout_ms < 0) return MakeError(ErrorCode::kInvalidArgument, "open timeout must not be negative");
  return Status::Ok();
}

namespace {

speed_t StandardSpeed(int baud) {
  switch (baud) {
    case 50: return B50;
    case 75: return B75;
    case 110: return B110;
    case 134: return B134;
    case 150: return B150;
    case 200: return B200;
    case 300: return B300;
    case 600: return B600;
    case 1200: return B1200;
    case 1800: return B1800;
    case 2400: return B2400;
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 576000: return B576000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 1152000: return B1152000;
    case 1500000: return B1500000;
    case 2000000: return B2000000;
    case 2500000: return B2500000;
    case 3000000: return B3000000;
    case 3500000: return B3500000;
    case 4000000: return B4000000;
    default: return 0;
  }
}

class SerialPort final : public Transport {
 public:
  SerialPort(int fd, std::string path, int baud) : fd_(fd), path_(std::move(path)), baud_(baud) {}
  ~SerialPort() override {
    if (fd_ >= 0) {
      ::ioctl(fd_, TIOCNXCL);
      ::close(fd_);
    }
  }

  Expected<size_t> Read(std::string& out, int timeout_ms) override {
    if (dead_) return Dead();
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, timeout_ms);
    if (ready < 0) {
      if (errno == EINTR) return size_t{0};
      return Fail("poll");
    }
    if (ready == 0) return size_t{0};
    if ((p.revents & POLLIN) == 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
      dead_ = true;
      return Dead();
    }
    char buffer[4096];
    const ssize_t n = ::read(fd_, buffer, sizeof(buffer));
    if (n > 0) {
      out.append(buffer, static_cast<size_t>(n));
      return static_cast<size_t>(n);
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return size_t{0};
    dead_ = true;  // read() == 0 after POLLIN is a hang-up; EIO is an unplugged device
    return Dead();
  }

  Status Write(std::string_view bytes, int timeout_ms) override {
    if (dead_) return Dead().error();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n > 0) {
        done += static_cast<size_t>(n);
        continue;
      }
      if (n < 0 && errno != EAGAIN && errno != EINTR) {
        dead_ = true;
        return Fail("write").error();
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                            deadline - std::chrono::steady_clock::now())
                            .count();
      if (left <= 0) {
        return MakeError(ErrorCode::kTimeout, path_ + ": write timed out (the controller is not reading)");
      }
      pollfd p{fd_, POLLOUT, 0};
      ::poll(&p, 1, static_cast<int>(left));
      if ((p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
        dead_ = true;
        return Dead().error();
      }
    }
    return Status::Ok();
  }

  void DiscardInput() override {
    if (!dead_) ::tcflush(fd_, TCIFLUSH);
  }

  std::string Describe() const override { return path_ + " at " + std::to_string(baud_) + " baud"; }

 private:
  Expected<size_t> Dead() const {
    return MakeError(ErrorCode::kIoError, path_ + ": disconnected (device closed or unplugged)");
  }
  Expected<size_t> Fail(const char* what) const {
    return MakeError(ErrorCode::kIoError, path_ + ": " + what + " failed: " + std::strerror(errno));
  }

  int fd_ = -1;
  std::string path_;
  int baud_ = 0;
  std::atomic<bool> dead_{false};  // a stop byte may be written from another thread
};

Error OpenError(const std::string& path, int err) {
  switch (err) {
    case ENOENT:
      return MakeError(ErrorCode::kNotFound, path + ": no such serial port");
    case EACCES:
    case EPERM:
      return MakeError(ErrorCode::kIoError,
                       path + ": permission denied (is the user in the 'dialout' group?)");
    case EBUSY:
      return MakeError(ErrorCode::kFailedPrecondition,
                       path + ": port is busy (opened exclusively by another program)");
    default:
      return MakeError(ErrorCode::kIoError, path + ": cannot open: " + std::strerror(err));
  }
}

}  // namespace

Expected<std::unique_ptr<Transport>> OpenSerialPort(const std::string& path, const SerialOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  if (path.empty()) return MakeError(ErrorCode::kInvalidArgument, "no serial port given");
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return OpenError(path, errno);
  auto close_with = [fd](Error e) {
    ::close(fd);
    return e;
  };
  if (!::isatty(fd)) {
    return close_with(MakeError(ErrorCode::kInvalidArgument, path + ": not a serial device"));
  }
  if (options.exclusive && ::ioctl(fd, TIOCEXCL) != 0) {
    return close_with(OpenError(path, errno));
  }
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) return close_with(OpenError(path, errno));
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS | CSIZE);
  tio.c_cflag |= CS8;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  const speed_t speed = StandardSpeed(options.baud);
  if (speed != 0) {
    ::cfsetispeed(&tio, speed);
    ::cfsetospeed(&tio, speed);
  }
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) return close_with(OpenError(path, errno));
  if (speed == 0) {
    const Status custom = internal::SetCustomBaud(fd, options.baud);
    if (!custom.ok()) {
      return close_with(MakeError(custom.error().code, path + ": " + custom.error().message));
    }
  }
  if (options.assert_dtr) {
    int bits = TIOCM_DTR | TIOCM_RTS;
    ::ioctl(fd, TIOCMBIS, &bits);  // not supported on pseudo-terminals: harmless there
  }
  ::tcflush(fd, TCIOFLUSH);
  return std::unique_ptr<Transport>(new SerialPort(fd, path, options.baud));
}

}  // namespace anthesis::robot
