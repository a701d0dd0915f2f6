// driver::KinectDevice on the stand-in Kinect through Debian's real libOpenNI2, without ROS: what the driver
// nodelet relies on (pairs only while wanted, buffers of the right size, corrupt frames counted and held back,
// no device and unplugs reported and survived). Linked into the stand-in test executable, whose RPATH makes
// OpenNI2 load only the stand-in. Wall-clock bounds are generous and only guard against hangs.

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/driver/kinect_device.h"

namespace {

using namespace kinect_vo::driver;

bool waitUntil(const std::function<bool()>& done, double seconds = 30.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

// A device with hooks that record what it hands on.
class Device : public ::testing::Test {
 protected:
  void start(DeviceSettings settings = DeviceSettings()) {
    EXPECT_TRUE(settings.sanitise().empty());
    DeviceHooks hooks;
    hooks.wanted = [this] { return wanted.load(); };
    hooks.host_time = [this] { return static_cast<double>(++clock); };
    hooks.on_pair = [this](DevicePair& pair) {
      std::lock_guard<std::mutex> lock(mutex);
      pairs.push_back(std::move(pair));
    };
    hooks.log = [this](LogLevel level, const std::string& text) {
      std::lock_guard<std::mutex> lock(mutex);
      logged.push_back((level == LogLevel::kError ? "E " : level == LogLevel::kWarn ? "W " : "I ") + text);
    };
    device.reset(new KinectDevice(settings, std::move(hooks)));
    device->start();
  }
  void TearDown() override {
    device.reset();  // stops the thread and OpenNI before the stand-in's settings go
    for (const char* name : {"KINECT_STANDIN_DATASET", "KINECT_STANDIN_UNPLUG_FILE", "KINECT_STANDIN_CORRUPT_EVERY"})
      ::unsetenv(name);
  }
  std::size_t pairCount() {
    std::lock_guard<std::mutex> lock(mutex);
    return pairs.size();
  }
  bool loggedSomething(const std::string& start) {
    std::lock_guard<std::mutex> lock(mutex);
    for (const std::string& line : logged)
      if (line.rfind(start, 0) == 0) return true;
    return false;
  }

  std::atomic<bool> wanted{false};
  std::atomic<int> clock{0};
  std::mutex mutex;
  std::vector<DevicePair> pairs;
  std::vector<std::string> logged;
  std::unique_ptr<KinectDevice> device;
};

TEST_F(Device, StreamsPairsOnlyWhileWanted) {
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  start();
  ASSERT_TRUE(waitUntil([&] {
    return device->status().state == "connected, idle (no subscriber)" || device->status().state == "connected";
  })) << device->status().state
      << ": " << device->status().problem;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(pairCount(), 0u);  // nobody wants them: the streams do not run

  wanted = true;
  device->wake();
  ASSERT_TRUE(waitUntil([&] { return pairCount() >= 10; })) << pairCount() << " pairs";
  wanted = false;
  device->wake();
  ASSERT_TRUE(waitUntil([&] { return device->status().state == "connected, idle (no subscriber)"; }));
  const DeviceStatus status = device->status();
  EXPECT_TRUE(status.registered);
  EXPECT_EQ(status.corrupt, 0u);
  EXPECT_GE(status.paired, 10u);
  EXPECT_FALSE(status.name.empty());
  EXPECT_TRUE(loggedSomething("I opened"));

  std::lock_guard<std::mutex> lock(mutex);
  double last_stamp = 0.0;
  for (const DevicePair& p : pairs) {
    ASSERT_EQ(p.depth.data.size(), 640u * 480 * 2);
    ASSERT_EQ(p.colour.data.size(), 640u * 480 * 3);
    EXPECT_TRUE(p.registered);
    EXPECT_GT(p.colour_hfov, 0.5);
    EXPECT_GT(p.colour_vfov, 0.3);
    EXPECT_GT(p.colour.host_time, last_stamp);  // the stamps come from the host_time hook, in order
    last_stamp = p.colour.host_time;
  }
  EXPECT_GE(device->cost().count, 10u);
}

TEST_F(Device, WithoutRegistrationDepthStaysInItsOwnCamera) {
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  DeviceSettings settings;
  settings.registration = false;
  wanted = true;
  start(settings);
  ASSERT_TRUE(waitUntil([&] { return pairCount() >= 3; }));
  std::lock_guard<std::mutex> lock(mutex);
  for (const DevicePair& p : pairs) {
    EXPECT_FALSE(p.registered);
    EXPECT_GT(p.depth_hfov, 0.5);
  }
}

TEST_F(Device, CorruptFramesAreCountedAndNeverHandedOn) {
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  ::setenv("KINECT_STANDIN_CORRUPT_EVERY", "3", 1);
  wanted = true;
  start();
  ASSERT_TRUE(waitUntil([&] { return pairCount() >= 10 && device->status().corrupt >= 3; }));
  EXPECT_TRUE(loggedSomething("W dropped a corrupt"));
  std::lock_guard<std::mutex> lock(mutex);
  for (const DevicePair& p : pairs) {
    EXPECT_EQ(p.depth.data.size(), 640u * 480 * 2);
    EXPECT_EQ(p.colour.data.size(), 640u * 480 * 3);
  }
}

TEST_F(Device, NoDeviceIsReportedAndStopStillReturns) {
  // No KINECT_STANDIN_DATASET: the stand-in offers no device.
  DeviceSettings settings;
  settings.retry_period = 0.1;
  wanted = true;
  start(settings);
  ASSERT_TRUE(waitUntil([&] { return device->status().state == "no device"; })) << device->status().state;
  EXPECT_FALSE(device->status().problem.empty());
  EXPECT_TRUE(loggedSomething("W no Kinect"));
  EXPECT_EQ(summarise(device->status(), true).first, 2);
  device->stop();
  EXPECT_EQ(pairCount(), 0u);
}

TEST_F(Device, AnUnplugIsSurvivedAndStreamingResumes) {
  char dir[] = "/tmp/kinect_device_test_XXXXXX";
  ASSERT_NE(::mkdtemp(dir), nullptr);
  const std::string flag = std::string(dir) + "/unplugged";
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  ::setenv("KINECT_STANDIN_UNPLUG_FILE", flag.c_str(), 1);
  DeviceSettings settings;
  settings.retry_period = 0.1;
  wanted = true;
  start(settings);
  ASSERT_TRUE(waitUntil([&] { return pairCount() >= 5; }));
  std::ofstream(flag).put('1');
  ASSERT_TRUE(waitUntil([&] { return device->status().reconnects >= 1; }));
  EXPECT_TRUE(loggedSomething("W Kinect") || loggedSomething("W no frame"));
  const std::size_t before = pairCount();
  std::remove(flag.c_str());
  ASSERT_TRUE(waitUntil([&] { return pairCount() >= before + 5; })) << device->status().state;
  EXPECT_EQ(device->status().state, "streaming");
  ::rmdir(dir);
}

}  // namespace
