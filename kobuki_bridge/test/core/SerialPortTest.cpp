// The serial port against a pseudo-terminal pair: raw bytes both ways, hang-up detection, errors.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include "kobuki_bridge/serial_port.h"

using kobuki_bridge::SerialPort;

namespace {
struct Pty {
  int master = -1;
  std::string slave;
  Pty() {
    master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master >= 0 && grantpt(master) == 0 && unlockpt(master) == 0) slave = ptsname(master);
  }
  ~Pty() {
    if (master >= 0) close(master);
  }
};
}  // namespace

TEST(SerialPortTest, PassesEveryByteValueUnchangedBothWays) {
  Pty pty;
  ASSERT_FALSE(pty.slave.empty());
  SerialPort port;
  std::string error;
  ASSERT_TRUE(port.open(pty.slave, 115200, error)) << error;
  // All 256 byte values, including 0x0D, 0x11, 0x13 and 0x03, which a cooked tty would alter.
  std::vector<uint8_t> all(256);
  for (int i = 0; i < 256; ++i) all[static_cast<std::size_t>(i)] = static_cast<uint8_t>(i);
  ASSERT_EQ(write(pty.master, all.data(), all.size()), 256);
  std::vector<uint8_t> got;
  for (int tries = 0; tries < 50 && got.size() < 256; ++tries) {
    uint8_t buffer[512];
    std::size_t n = 0;
    const auto status = port.read(buffer, sizeof(buffer), n, 100, error);
    ASSERT_NE(status, SerialPort::ReadStatus::Disconnected) << error;
    got.insert(got.end(), buffer, buffer + n);
  }
  EXPECT_EQ(got, all);

  ASSERT_TRUE(port.write(all.data(), all.size(), 500, error)) << error;
  std::vector<uint8_t> echoed;
  for (int tries = 0; tries < 50 && echoed.size() < 256; ++tries) {
    pollfd pfd{pty.master, POLLIN, 0};
    if (poll(&pfd, 1, 100) > 0) {
      uint8_t buffer[512];
      const ssize_t n = read(pty.master, buffer, sizeof(buffer));
      if (n > 0) echoed.insert(echoed.end(), buffer, buffer + n);
    }
  }
  EXPECT_EQ(echoed, all);
}

TEST(SerialPortTest, TimeoutWhenNothingArrives) {
  Pty pty;
  SerialPort port;
  std::string error;
  ASSERT_TRUE(port.open(pty.slave, 115200, error)) << error;
  uint8_t buffer[16];
  std::size_t n = 99;
  EXPECT_EQ(port.read(buffer, sizeof(buffer), n, 20, error), SerialPort::ReadStatus::Timeout);
  EXPECT_EQ(n, 0u);
}

TEST(SerialPortTest, ClosingTheOtherEndIsADisconnect) {
  auto* pty = new Pty;
  SerialPort port;
  std::string error;
  ASSERT_TRUE(port.open(pty->slave, 115200, error)) << error;
  delete pty;  // the "USB cable" is pulled
  uint8_t buffer[16];
  std::size_t n = 0;
  SerialPort::ReadStatus status = SerialPort::ReadStatus::Timeout;
  for (int i = 0; i < 10 && status != SerialPort::ReadStatus::Disconnected; ++i)
    status = port.read(buffer, sizeof(buffer), n, 50, error);
  EXPECT_EQ(status, SerialPort::ReadStatus::Disconnected);
  EXPECT_FALSE(error.empty());
}

TEST(SerialPortTest, MissingDeviceGivesAClearError) {
  SerialPort port;
  std::string error;
  EXPECT_FALSE(port.open("kobuki_serial_port_test_no_such_device", 115200, error));
  EXPECT_NE(error.find("kobuki_serial_port_test_no_such_device"), std::string::npos);
  EXPECT_FALSE(port.isOpen());
}

TEST(SerialPortTest, NonTerminalIsRefused) {
  SerialPort port;
  std::string error;
  EXPECT_FALSE(port.open("/dev/null", 115200, error));
  EXPECT_NE(error.find("not a terminal"), std::string::npos);
}

TEST(SerialPortTest, UnsupportedBaudIsRefused) {
  Pty pty;
  SerialPort port;
  std::string error;
  EXPECT_FALSE(port.open(pty.slave, 12345, error));
  EXPECT_NE(error.find("baud"), std::string::npos);
}

TEST(SerialPortTest, WriteOnClosedPortFails) {
  SerialPort port;
  std::string error;
  const uint8_t byte = 0;
  EXPECT_FALSE(port.write(&byte, 1, 10, error));
  EXPECT_FALSE(error.empty());
}
