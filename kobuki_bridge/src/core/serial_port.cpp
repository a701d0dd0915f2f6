#include "kobuki_bridge/serial_port.h"

#include <cerrno>
#include <chrono>
#include <cstring>

#include <fcntl.h>
#include <linux/serial.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

namespace kobuki_bridge {
namespace {
bool baudConstant(int baud, speed_t& out) {
  switch (baud) {
    case 9600:
      out = B9600;
      return true;
    case 19200:
      out = B19200;
      return true;
    case 38400:
      out = B38400;
      return true;
    case 57600:
      out = B57600;
      return true;
    case 115200:
      out = B115200;
      return true;
    case 230400:
      out = B230400;
      return true;
    default:
      return false;
  }
}

std::string describeErrno(const std::string& what) { return what + ": " + std::strerror(errno); }
}  // namespace

SerialPort::~SerialPort() { close(); }

bool SerialPort::open(const std::string& device, int baud, std::string& error) {
  close();
  speed_t speed;
  if (!baudConstant(baud, speed)) {
    error = "unsupported baud rate " + std::to_string(baud);
    return false;
  }
  const int fd = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    error = describeErrno("cannot open " + device);
    return false;
  }
  if (!isatty(fd)) {
    error = device + " is not a terminal device";
    ::close(fd);
    return false;
  }
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) {
    error = describeErrno("tcgetattr on " + device);
    ::close(fd);
    return false;
  }
  cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~(CSTOPB | PARENB | CRTSCTS | CSIZE);
  tio.c_cflag |= CS8;
  tio.c_iflag &= ~(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  cfsetispeed(&tio, speed);
  cfsetospeed(&tio, speed);
  if (tcsetattr(fd, TCSANOW, &tio) != 0) {
    error = describeErrno("tcsetattr on " + device);
    ::close(fd);
    return false;
  }
  // Exclusive access so a second driver cannot interleave commands; low-latency mode asks the
  // FTDI driver not to batch bytes for 16 ms. Both are best effort (a pty supports neither fully).
  ioctl(fd, TIOCEXCL);
  serial_struct serial{};
  if (ioctl(fd, TIOCGSERIAL, &serial) == 0) {
    serial.flags |= ASYNC_LOW_LATENCY;
    ioctl(fd, TIOCSSERIAL, &serial);
  }
  tcflush(fd, TCIOFLUSH);
  fd_ = fd;
  device_ = device;
  return true;
}

void SerialPort::close() {
  if (fd_ >= 0) {
    // Drop exclusivity first: on a pseudo-terminal the flag outlives our descriptor and would make
    // our own reopen fail with EBUSY for non-root users.
    ioctl(fd_, TIOCNXCL);
    ::close(fd_);
    fd_ = -1;
  }
}

SerialPort::ReadStatus SerialPort::read(uint8_t* buffer, std::size_t capacity, std::size_t& received, int timeout_ms,
                                        std::string& error) {
  received = 0;
  if (fd_ < 0) {
    error = "port not open";
    return ReadStatus::Disconnected;
  }
  pollfd pfd{fd_, POLLIN, 0};
  const int ready = ::poll(&pfd, 1, timeout_ms);
  if (ready < 0) {
    if (errno == EINTR) return ReadStatus::Timeout;
    error = describeErrno("poll");
    return ReadStatus::Disconnected;
  }
  if (ready == 0) return ReadStatus::Timeout;
  if (pfd.revents & POLLIN) {
    const ssize_t n = ::read(fd_, buffer, capacity);
    if (n > 0) {
      received = static_cast<std::size_t>(n);
      return ReadStatus::Data;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return ReadStatus::Timeout;
    error = n == 0 ? "end of file (device hung up)" : describeErrno("read");
    return ReadStatus::Disconnected;
  }
  error = (pfd.revents & POLLNVAL) ? "invalid descriptor" : (pfd.revents & POLLHUP) ? "hang-up" : "device error";
  return ReadStatus::Disconnected;
}

bool SerialPort::write(const uint8_t* data, std::size_t size, int timeout_ms, std::string& error) {
  if (fd_ < 0) {
    error = "port not open";
    return false;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd_, data + done, size - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      error = describeErrno("write");
      return false;
    }
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      error = "write timed out";
      return false;
    }
    pollfd pfd{fd_, POLLOUT, 0};
    if (::poll(&pfd, 1, static_cast<int>(left.count())) < 0 && errno != EINTR) {
      error = describeErrno("poll for write");
      return false;
    }
    if (pfd.revents & (POLLHUP | POLLERR | POLLNVAL)) {
      error = "hang-up while writing";
      return false;
    }
  }
  return true;
}
}  // namespace kobuki_bridge
