# The Kinect driver nodelet (kinect_vo/KinectDriver), the stand-in OpenNI2 Kinect plugin and their tests.
#
# include()d from kinect_vo/CMakeLists.txt after catkin_package(), once kinect_vo_core (the stand-in reads TUM
# directories with it) and kinect_vo_conversions (the nodelet's messages) are defined. The including file must find these catkin components, so that
# ${catkin_LIBRARIES} and ${catkin_INCLUDE_DIRS} carry them:
#   roscpp nodelet pluginlib image_transport camera_info_manager diagnostic_updater sensor_msgs
# Debian packages: libopenni2-dev (OpenNI2 2.2, with Driver/OniDriverAPI.h), libnodeletlib-dev,
#   libimage-transport-dev, libcamera-info-manager-dev, libdiagnostic-updater-dev, libopencv-dev;
#   tests also googletest, python3-rostest, python3-sensor-msgs, python3-diagnostic-msgs, python3-numpy.
# With -DCI=ON (./setup.sh passes it when CI=true) a missing piece that would leave the driver or one of its
# tests out is a configure error instead of a warning.
#
# Layout in the devel (and install) space:
#   lib/libkinect_vo_driver.so                          the nodelet (driver_plugins.xml)
#   share/kinect_vo/standin_openni2/libOpenNI2.so.0     a link to the system's libOpenNI2
#   share/kinect_vo/standin_openni2/OpenNI2/Drivers/libKinectStandin.so.0
# libOpenNI2 loads its drivers from <dir it was loaded from>/OpenNI2/Drivers/, so a process started with
# LD_LIBRARY_PATH=<share/kinect_vo/standin_openni2> sees the stand-in and nothing else. Launch files find the
# folder as $(find kinect_vo)/standin_openni2 (roslaunch resolves it in the devel or install space).

# kinect_vo's folder (as the workspace sees it), and the repository root (launch/, bags/) beside kinect_vo,
# resolved, since workspaces link packages in.
get_filename_component(KINECT_DRIVER_PKG_DIR ${CMAKE_CURRENT_LIST_DIR}/.. ABSOLUTE)
get_filename_component(KINECT_DRIVER_REPO_DIR ${CMAKE_CURRENT_LIST_DIR} REALPATH)
get_filename_component(KINECT_DRIVER_REPO_DIR ${KINECT_DRIVER_REPO_DIR} DIRECTORY)
get_filename_component(KINECT_DRIVER_REPO_DIR ${KINECT_DRIVER_REPO_DIR} DIRECTORY)

find_path(KINECT_OPENNI2_INCLUDE_DIR NAMES OpenNI.h Driver/OniDriverAPI.h PATH_SUFFIXES openni2)
find_library(KINECT_OPENNI2_LIBRARY NAMES OpenNI2)
if(NOT KINECT_OPENNI2_INCLUDE_DIR OR NOT KINECT_OPENNI2_LIBRARY)
  # Without it the driver and its 2 gtests and 5 rostests vanish: a warning for a user, an error for CI.
  if(CI)
    message(FATAL_ERROR "kinect_driver: OpenNI2 not found (Debian: libopenni2-dev): under CI the driver and its tests must be built")
  endif()
  message(WARNING "kinect_driver: OpenNI2 not found (Debian: libopenni2-dev); the Kinect driver is not built")
  return()
endif()
if(NOT OpenCV_FOUND)  # kinect_vo/CMakeLists.txt finds it (with more components); do not narrow its OpenCV_LIBS
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
endif()
find_package(Threads REQUIRED)

# ROS-free pieces (pairing, frame checks, intrinsics), tested without a master.
add_library(kinect_vo_driver_core STATIC ${KINECT_DRIVER_PKG_DIR}/src/driver/frame_pairing.cpp)
target_include_directories(kinect_vo_driver_core PUBLIC ${KINECT_DRIVER_PKG_DIR}/include)
set_target_properties(kinect_vo_driver_core PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_STANDARD 17)

# The device on OpenNI2 (ROS-free: threads, reconnects, pairing), and the nodelet that wires it to ROS (messages
# through kinect_vo's conversions).
add_library(kinect_vo_driver_device STATIC ${KINECT_DRIVER_PKG_DIR}/src/driver/kinect_device.cpp)
target_include_directories(kinect_vo_driver_device PUBLIC ${KINECT_DRIVER_PKG_DIR}/include)
target_include_directories(kinect_vo_driver_device SYSTEM PUBLIC ${KINECT_OPENNI2_INCLUDE_DIR})
target_link_libraries(kinect_vo_driver_device kinect_vo_driver_core ${KINECT_OPENNI2_LIBRARY} Threads::Threads)
set_target_properties(kinect_vo_driver_device PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_STANDARD 17)

add_library(kinect_vo_driver ${KINECT_DRIVER_PKG_DIR}/src/driver/kinect_driver_nodelet.cpp)
target_include_directories(kinect_vo_driver PRIVATE ${KINECT_DRIVER_PKG_DIR}/include)
target_include_directories(kinect_vo_driver SYSTEM PRIVATE ${catkin_INCLUDE_DIRS} ${KINECT_OPENNI2_INCLUDE_DIR})
target_link_libraries(kinect_vo_driver kinect_vo_driver_device kinect_vo_conversions ${catkin_LIBRARIES})
set_target_properties(kinect_vo_driver PROPERTIES CXX_STANDARD 17)
if(catkin_EXPORTED_TARGETS)
  add_dependencies(kinect_vo_driver ${catkin_EXPORTED_TARGETS})
endif()

# The stand-in Kinect: an OpenNI2 driver plugin, in a private Drivers folder of its own.
set(KINECT_STANDIN_DIR_NAME standin_openni2)
set(KINECT_STANDIN_DEVEL_DIR ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}/${KINECT_STANDIN_DIR_NAME})
add_library(kinect_standin_openni2 MODULE
  ${KINECT_DRIVER_PKG_DIR}/openni2_standin/standin_driver.cpp
  ${KINECT_DRIVER_PKG_DIR}/openni2_standin/standin_source.cpp)
target_include_directories(kinect_standin_openni2 PRIVATE ${KINECT_DRIVER_PKG_DIR}/include
  ${KINECT_DRIVER_PKG_DIR}/openni2_standin)
target_include_directories(kinect_standin_openni2 SYSTEM PRIVATE ${KINECT_OPENNI2_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(kinect_standin_openni2 kinect_vo_core ${OpenCV_LIBS} Threads::Threads)
# OpenNI2 loads only files named lib*.so.0 from its Drivers folder.
set_target_properties(kinect_standin_openni2 PROPERTIES
  CXX_STANDARD 17
  OUTPUT_NAME KinectStandin PREFIX lib SUFFIX .so.0
  LIBRARY_OUTPUT_DIRECTORY ${KINECT_STANDIN_DEVEL_DIR}/OpenNI2/Drivers)
get_filename_component(KINECT_OPENNI2_REAL ${KINECT_OPENNI2_LIBRARY} REALPATH)
file(MAKE_DIRECTORY ${KINECT_STANDIN_DEVEL_DIR})
file(CREATE_LINK ${KINECT_OPENNI2_REAL} ${KINECT_STANDIN_DEVEL_DIR}/libOpenNI2.so.0 SYMBOLIC)

install(TARGETS kinect_vo_driver
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS kinect_standin_openni2
  LIBRARY DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/${KINECT_STANDIN_DIR_NAME}/OpenNI2/Drivers)
install(CODE "file(MAKE_DIRECTORY \"\$ENV{DESTDIR}${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}/${KINECT_STANDIN_DIR_NAME}\")
  file(CREATE_LINK \"${KINECT_OPENNI2_REAL}\" \"\$ENV{DESTDIR}${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}/${KINECT_STANDIN_DIR_NAME}/libOpenNI2.so.0\" SYMBOLIC)")
install(FILES ${KINECT_DRIVER_PKG_DIR}/driver_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(PROGRAMS ${KINECT_DRIVER_PKG_DIR}/scripts/setup_real_kinect.sh
  ${KINECT_DRIVER_PKG_DIR}/test/driver/benchmark_driver.sh
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/scripts)

if(CATKIN_ENABLE_TESTING)
  # Pairing, frame checks, intrinsics, and the stand-in's frame source: no master, no OpenNI.
  catkin_add_gtest(kinect_vo_driver_tests
    ${KINECT_DRIVER_PKG_DIR}/test/core/test_main.cpp
    ${KINECT_DRIVER_PKG_DIR}/test/driver/FramePairingTest.cpp
    ${KINECT_DRIVER_PKG_DIR}/test/driver/StandinSourceTest.cpp
    ${KINECT_DRIVER_PKG_DIR}/openni2_standin/standin_source.cpp)
  if(TARGET kinect_vo_driver_tests)
    target_include_directories(kinect_vo_driver_tests PRIVATE ${KINECT_DRIVER_PKG_DIR}/openni2_standin)
    target_link_libraries(kinect_vo_driver_tests kinect_vo_driver_core kinect_vo_core ${OpenCV_LIBS})
  elseif(CI)  # catkin_add_gtest only warns without googletest
    message(FATAL_ERROR "kinect_driver: googletest not found: kinect_vo_driver_tests would not be built")
  endif()

  # The stand-in through the real libOpenNI2, as the driver uses it. The test finds libOpenNI2 through its
  # RPATH (DT_RPATH, which wins over LD_LIBRARY_PATH) in the private folder, so OpenNI2 loads only the stand-in.
  # KinectDevice (the driver without ROS) runs on the stand-in in the same executable.
  catkin_add_gtest(kinect_vo_standin_openni2_test
    ${KINECT_DRIVER_PKG_DIR}/test/core/test_main.cpp
    ${KINECT_DRIVER_PKG_DIR}/test/driver/StandinOpenni2Test.cpp
    ${KINECT_DRIVER_PKG_DIR}/test/driver/KinectDeviceTest.cpp)
  if(TARGET kinect_vo_standin_openni2_test)
    target_include_directories(kinect_vo_standin_openni2_test SYSTEM PRIVATE ${KINECT_OPENNI2_INCLUDE_DIR})
    target_link_libraries(kinect_vo_standin_openni2_test kinect_vo_driver_device ${KINECT_OPENNI2_LIBRARY}
      Threads::Threads)
    target_compile_definitions(kinect_vo_standin_openni2_test PRIVATE
      KINECT_STANDIN_TEST_DATASET="${KINECT_DRIVER_REPO_DIR}/bags/tum_fr1_rpy_sample")
    set_target_properties(kinect_vo_standin_openni2_test PROPERTIES
      BUILD_RPATH ${KINECT_STANDIN_DEVEL_DIR} SKIP_BUILD_RPATH OFF CXX_STANDARD 17)
    target_link_options(kinect_vo_standin_openni2_test PRIVATE -Wl,--disable-new-dtags)
    add_dependencies(kinect_vo_standin_openni2_test kinect_standin_openni2)
  elseif(CI)
    message(FATAL_ERROR "kinect_driver: googletest not found: kinect_vo_standin_openni2_test would not be built")
  endif()

  # The nodelet on the stand-in: one rostest per file. They start it through the bringup package's
  # launch/kinect_driver.launch; robot_standin.test runs launch/robot.launch, which needs every package.
  find_package(rostest REQUIRED)
  file(GLOB KINECT_DRIVER_ROSTESTS CONFIGURE_DEPENDS ${KINECT_DRIVER_PKG_DIR}/test/driver/*.test)
  foreach(t ${KINECT_DRIVER_ROSTESTS})
    if(NOT EXISTS ${KINECT_DRIVER_REPO_DIR}/launch/kinect_driver.launch)
      if(CI)
        message(FATAL_ERROR "kinect_driver: launch/kinect_driver.launch not found beside kinect_vo: ${t} would not run")
      endif()
      message(STATUS "kinect_driver: launch/kinect_driver.launch not found beside kinect_vo, skipping ${t}")
      continue()
    endif()
    if(t MATCHES "robot_standin\\.test$" AND NOT (EXISTS ${KINECT_DRIVER_REPO_DIR}/launch/robot.launch AND
       EXISTS ${KINECT_DRIVER_REPO_DIR}/octomap_sink/package.xml))
      if(CI)
        message(FATAL_ERROR "kinect_driver: launch/robot.launch or octomap_sink not found: ${t} would not run")
      endif()
      message(STATUS "kinect_driver: launch/robot.launch or octomap_sink not found, skipping ${t}")
      continue()
    endif()
    add_rostest(${t} DEPENDENCIES kinect_vo_driver kinect_standin_openni2)
  endforeach()
endif()
