// POSIX serial port in raw 8N1 mode (works on FTDI ttyUSB devices and on pseudo-terminals).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace kobuki_bridge {
class SerialPort {
 public:
  enum class ReadStatus {
    Data,          ///< at least one byte received
    Timeout,       ///< nothing within the timeout
    Disconnected,  ///< hang-up or I/O error: close and reopen
  };

  SerialPort() = default;
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  /// Opens device (following symlinks) at baud [baud/s], raw 8N1, no flow control, exclusive,
  /// with stale input flushed. On failure returns false and a readable reason in error.
  bool open(const std::string& device, int baud, std::string& error);
  void close();
  bool isOpen() const { return fd_ >= 0; }
  /// The open descriptor or -1 (for a last stop command written from a signal handler).
  int fileDescriptor() const { return fd_; }

  /// Waits up to timeout_ms [ms] and reads at most capacity bytes into buffer; received is
  /// set to the count. error describes a Disconnected result.
  ReadStatus read(uint8_t* buffer, std::size_t capacity, std::size_t& received, int timeout_ms, std::string& error);

  /// Writes all size bytes within timeout_ms [ms]; false (with error) on failure or timeout.
  bool write(const uint8_t* data, std::size_t size, int timeout_ms, std::string& error);

  /// Opened device path as given to open().
  const std::string& device() const { return device_; }

 private:
  int fd_ = -1;
  std::string device_;
};
}  // namespace kobuki_bridge
