// The stand-in Kinect through Debian's real libOpenNI2, as the driver nodelet uses it. This executable finds
// libOpenNI2.so.0 in the stand-in's private folder (its RPATH), so OpenNI2 loads only the stand-in plugin.

#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>

#include <OpenNI.h>
#include <gtest/gtest.h>

namespace {

using Clock = std::chrono::steady_clock;

const char* const kStandinVars[] = {"KINECT_STANDIN_DATASET",       "KINECT_STANDIN_LOOP",
                                    "KINECT_STANDIN_UNPLUG_FILE",   "KINECT_STANDIN_UNPLUG_AT",
                                    "KINECT_STANDIN_UNPLUG_FOR",    "KINECT_STANDIN_CORRUPT_EVERY",
                                    "KINECT_STANDIN_DEPTH_DELAY_MS"};

// OpenNI2 initialised with the stand-in's settings (it reads them when it loads the plugin), shut down after.
class OpenNI2 : public ::testing::Test {
 protected:
  void start() { ASSERT_EQ(openni::OpenNI::initialize(), openni::STATUS_OK) << openni::OpenNI::getExtendedError(); }
  void TearDown() override {
    openni::OpenNI::shutdown();
    for (const char* name : kStandinVars) ::unsetenv(name);
  }
};

struct Listener : openni::OpenNI::DeviceConnectedListener, openni::OpenNI::DeviceDisconnectedListener {
  std::atomic<int> connected{0}, disconnected{0};
  void onDeviceConnected(const openni::DeviceInfo*) override { ++connected; }
  void onDeviceDisconnected(const openni::DeviceInfo*) override { ++disconnected; }
};

bool waitUntil(const std::atomic<int>& counter, int value, double seconds) {
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    if (counter >= value) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return counter >= value;
}

// First column of the synthetic box (colour 230 in R, or 1000 mm in depth) on row 240, or -1.
int boxLeft(const openni::VideoFrameRef& frame) {
  const int y = 240;
  for (int x = 0; x < frame.getWidth(); ++x) {
    if (frame.getVideoMode().getPixelFormat() == openni::PIXEL_FORMAT_RGB888) {
      const auto* row = static_cast<const openni::RGB888Pixel*>(frame.getData()) + y * frame.getWidth();
      if (row[x].r == 230) return x;
    } else {
      const auto* row = static_cast<const openni::DepthPixel*>(frame.getData()) + y * frame.getWidth();
      if (row[x] == 1000) return x;
    }
  }
  return -1;
}

bool findMode(const openni::SensorInfo* info, openni::PixelFormat format) {
  if (!info) return false;
  const auto& modes = info->getSupportedVideoModes();
  for (int i = 0; i < modes.getSize(); ++i)
    if (modes[i].getPixelFormat() == format && modes[i].getResolutionX() == 640 && modes[i].getResolutionY() == 480 &&
        modes[i].getFps() == 30)
      return true;
  return false;
}

void openStreams(openni::Device& device, openni::VideoStream& depth, openni::VideoStream& colour) {
  ASSERT_EQ(depth.create(device, openni::SENSOR_DEPTH), openni::STATUS_OK);
  ASSERT_EQ(colour.create(device, openni::SENSOR_COLOR), openni::STATUS_OK);
  openni::VideoMode dm, cm;
  dm.setPixelFormat(openni::PIXEL_FORMAT_DEPTH_1_MM);
  dm.setResolution(640, 480);
  dm.setFps(30);
  cm.setPixelFormat(openni::PIXEL_FORMAT_RGB888);
  cm.setResolution(640, 480);
  cm.setFps(30);
  ASSERT_EQ(depth.setVideoMode(dm), openni::STATUS_OK);
  ASSERT_EQ(colour.setVideoMode(cm), openni::STATUS_OK);
}

}  // namespace

TEST_F(OpenNI2, LoadsOnlyTheStandinFromItsPrivateFolder) {
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  start();
  std::ifstream maps("/proc/self/maps");
  std::string text((std::istreambuf_iterator<char>(maps)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("libKinectStandin.so.0"), std::string::npos);
  for (const char* other : {"libPS1080", "libOniFile", "libDummyDevice", "libPSLink", "libFreenectDriver"})
    EXPECT_EQ(text.find(other), std::string::npos) << other << " was loaded too";
  openni::Array<openni::DeviceInfo> devices;
  openni::OpenNI::enumerateDevices(&devices);
  ASSERT_EQ(devices.getSize(), 1);
  EXPECT_STREQ(devices[0].getUri(), "standin://kinect");
  EXPECT_EQ(devices[0].getUsbVendorId(), 0x045e);
}

TEST_F(OpenNI2, NoDatasetMeansNoDevice) {
  start();
  openni::Array<openni::DeviceInfo> devices;
  openni::OpenNI::enumerateDevices(&devices);
  EXPECT_EQ(devices.getSize(), 0);
  openni::Device device;
  EXPECT_NE(device.open(openni::ANY_DEVICE), openni::STATUS_OK);
}

TEST_F(OpenNI2, OffersTheKinectModesRegistrationAndFieldOfView) {
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  start();
  openni::Device device;
  ASSERT_EQ(device.open(openni::ANY_DEVICE), openni::STATUS_OK);
  EXPECT_TRUE(findMode(device.getSensorInfo(openni::SENSOR_DEPTH), openni::PIXEL_FORMAT_DEPTH_1_MM));
  EXPECT_TRUE(findMode(device.getSensorInfo(openni::SENSOR_COLOR), openni::PIXEL_FORMAT_RGB888));
  EXPECT_EQ(device.getSensorInfo(openni::SENSOR_IR), nullptr);
  EXPECT_TRUE(device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR));
  EXPECT_EQ(device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR), openni::STATUS_OK);
  EXPECT_EQ(device.getImageRegistrationMode(), openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR);
  openni::VideoStream depth, colour;
  openStreams(device, depth, colour);
  EXPECT_NEAR(colour.getHorizontalFieldOfView(), 2.0 * std::atan(320.0 / 525.0), 1e-6);
  EXPECT_NEAR(colour.getVerticalFieldOfView(), 2.0 * std::atan(240.0 / 525.0), 1e-6);
  EXPECT_EQ(depth.getMaxPixelValue(), 10000);
  openni::VideoMode odd;
  odd.setPixelFormat(openni::PIXEL_FORMAT_DEPTH_1_MM);
  odd.setResolution(320, 240);
  odd.setFps(30);
  EXPECT_NE(depth.setVideoMode(odd), openni::STATUS_OK);
  depth.destroy();
  colour.destroy();
  device.close();
}

// Free-running streams at 30 Hz; registered depth has its edges where colour has them, unregistered depth
// is shifted by the baseline disparity (13 px at 1 m).
TEST_F(OpenNI2, StreamsAt30HzWithAndWithoutRegistration) {
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  start();
  openni::Device device;
  ASSERT_EQ(device.open("standin://kinect"), openni::STATUS_OK);
  openni::VideoStream depth, colour;
  openStreams(device, depth, colour);
  for (bool registered : {true, false}) {
    ASSERT_EQ(device.setImageRegistrationMode(registered ? openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR
                                                         : openni::IMAGE_REGISTRATION_OFF),
              openni::STATUS_OK);
    ASSERT_EQ(depth.start(), openni::STATUS_OK);
    ASSERT_EQ(colour.start(), openni::STATUS_OK);
    std::set<int> colour_lefts, depth_lefts;
    int frames[2] = {0, 0};
    const auto t0 = Clock::now();
    while (Clock::now() - t0 < std::chrono::milliseconds(1000)) {
      openni::VideoStream* streams[] = {&depth, &colour};
      int ready = -1;
      if (openni::OpenNI::waitForAnyStream(streams, 2, &ready, 200) != openni::STATUS_OK) continue;
      openni::VideoFrameRef frame;
      ASSERT_EQ(streams[ready]->readFrame(&frame), openni::STATUS_OK);
      ASSERT_EQ(frame.getWidth(), 640);
      ASSERT_EQ(frame.getHeight(), 480);
      ASSERT_EQ(frame.getDataSize(), 640 * 480 * (ready == 0 ? 2 : 3));
      ++frames[ready];
      (ready == 0 ? depth_lefts : colour_lefts).insert(boxLeft(frame));
    }
    depth.stop();
    colour.stop();
    EXPECT_GE(frames[0], 25) << "depth frames in 1 s";
    EXPECT_LE(frames[0], 35);
    EXPECT_GE(frames[1], 25) << "colour frames in 1 s";
    EXPECT_LE(frames[1], 35);
    int matched = 0;
    for (int left : depth_lefts) matched += colour_lefts.count(registered ? left : left - 13);
    EXPECT_GE(matched, static_cast<int>(depth_lefts.size()) - 1) << (registered ? "registered" : "unregistered");
  }
  depth.destroy();
  colour.destroy();
  device.close();
}

TEST_F(OpenNI2, UnplugRaisesEventsStopsStreamsAndTheDeviceComesBack) {
  std::string dir_template = (std::filesystem::temp_directory_path() / "kinect_standin_unplug_XXXXXX").string();
  const std::string dir = ::mkdtemp(&dir_template[0]);
  const std::string flag = dir + "/unplugged";
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  ::setenv("KINECT_STANDIN_UNPLUG_FILE", flag.c_str(), 1);
  start();
  Listener listener;
  openni::OpenNI::addDeviceConnectedListener(&listener);
  openni::OpenNI::addDeviceDisconnectedListener(&listener);
  openni::Device device;
  ASSERT_EQ(device.open(openni::ANY_DEVICE), openni::STATUS_OK);
  openni::VideoStream depth, colour;
  openStreams(device, depth, colour);
  ASSERT_EQ(depth.start(), openni::STATUS_OK);
  openni::VideoStream* streams[] = {&depth};
  int ready = -1;
  ASSERT_EQ(openni::OpenNI::waitForAnyStream(streams, 1, &ready, 500), openni::STATUS_OK);

  std::ofstream(flag) << "unplugged\n";
  ASSERT_TRUE(waitUntil(listener.disconnected, 1, 1.0));
  openni::VideoFrameRef frame;
  while (openni::OpenNI::waitForAnyStream(streams, 1, &ready, 0) == openni::STATUS_OK) depth.readFrame(&frame);
  EXPECT_EQ(openni::OpenNI::waitForAnyStream(streams, 1, &ready, 300), openni::STATUS_TIME_OUT);
  openni::Device absent;
  EXPECT_NE(absent.open(openni::ANY_DEVICE), openni::STATUS_OK);

  std::remove(flag.c_str());
  ASSERT_TRUE(waitUntil(listener.connected, 1, 1.0));
  depth.destroy();
  colour.destroy();
  device.close();
  openni::Device again;
  ASSERT_EQ(again.open(openni::ANY_DEVICE), openni::STATUS_OK);
  openni::VideoStream depth2, colour2;
  openStreams(again, depth2, colour2);
  ASSERT_EQ(depth2.start(), openni::STATUS_OK);
  openni::VideoStream* streams2[] = {&depth2};
  EXPECT_EQ(openni::OpenNI::waitForAnyStream(streams2, 1, &ready, 500), openni::STATUS_OK);
  depth2.destroy();
  colour2.destroy();
  again.close();
  openni::OpenNI::removeDeviceConnectedListener(&listener);
  openni::OpenNI::removeDeviceDisconnectedListener(&listener);
  ::rmdir(dir.c_str());
}

TEST_F(OpenNI2, CorruptFramesComeAtTheWrongSize) {
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  ::setenv("KINECT_STANDIN_CORRUPT_EVERY", "3", 1);
  start();
  openni::Device device;
  ASSERT_EQ(device.open(openni::ANY_DEVICE), openni::STATUS_OK);
  openni::VideoStream depth, colour;
  openStreams(device, depth, colour);
  ASSERT_EQ(colour.start(), openni::STATUS_OK);
  int small = 0, full = 0;
  for (int i = 0; i < 9; ++i) {
    openni::VideoFrameRef frame;
    ASSERT_EQ(colour.readFrame(&frame), openni::STATUS_OK);
    (frame.getWidth() == 320 && frame.getDataSize() == 320 * 240 * 3 ? small : full) += 1;
  }
  EXPECT_EQ(small, 3);
  EXPECT_EQ(full, 6);
  colour.destroy();
  depth.destroy();
  device.close();
}

#ifdef KINECT_STANDIN_TEST_DATASET
TEST_F(OpenNI2, ServesATumDirectoryInMillimetres) {
  struct stat st;
  if (::stat(KINECT_STANDIN_TEST_DATASET "/associations.txt", &st) != 0) GTEST_SKIP() << "no sample data";
  ::setenv("KINECT_STANDIN_DATASET", KINECT_STANDIN_TEST_DATASET, 1);
  start();
  openni::Device device;
  ASSERT_EQ(device.open(openni::ANY_DEVICE), openni::STATUS_OK);
  openni::VideoStream depth, colour;
  openStreams(device, depth, colour);
  ASSERT_EQ(depth.start(), openni::STATUS_OK);
  openni::VideoFrameRef frame;
  ASSERT_EQ(depth.readFrame(&frame), openni::STATUS_OK);
  ASSERT_EQ(frame.getWidth(), 640);
  const auto* mm = static_cast<const openni::DepthPixel*>(frame.getData());
  int valid = 0;
  double sum = 0.0;
  for (int i = 0; i < 640 * 480; ++i)
    if (mm[i] > 0) {
      ++valid;
      sum += mm[i];
    }
  ASSERT_GT(valid, 640 * 480 / 4);
  const double mean = sum / valid;
  EXPECT_GT(mean, 300.0);  // an office scene, in millimetres (TUM's 5000 per metre would read 5x larger)
  EXPECT_LT(mean, 6000.0);
  depth.destroy();
  colour.destroy();
  device.close();
}
#endif
