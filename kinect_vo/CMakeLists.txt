cmake_minimum_required(VERSION 3.10)
project(kinect_vo)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

find_package(catkin REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d)
find_package(Eigen3 REQUIRED)
find_package(yaml-cpp REQUIRED)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/setup.py)
  catkin_python_setup()
endif()

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES kinect_vo_core
  DEPENDS OpenCV
)

include_directories(include ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})

# ROS-free core: everything the visual odometry computes.
# Core sources and tests are globbed (re-checked at every build) so adding a core file needs no CMake edit.
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cpp)
add_library(kinect_vo_core ${CORE_SOURCES})
target_link_libraries(kinect_vo_core ${OpenCV_LIBS} yaml-cpp)

add_executable(kinect_vo_offline src/tools/kinect_vo_offline.cpp)
target_link_libraries(kinect_vo_offline kinect_vo_core)

# The offline tools go on PATH through devel/setup.bash (catkin adds devel/lib to PATH only for
# CATKIN_GLOBAL_BIN_DESTINATION), so install them there.
set_target_properties(kinect_vo_offline PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_BIN_DESTINATION})

install(TARGETS kinect_vo_core
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS kinect_vo_offline RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/scripts/kinect_vo_evaluate)
  catkin_install_python(PROGRAMS scripts/kinect_vo_evaluate DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
endif()

if(CATKIN_ENABLE_TESTING)
  file(GLOB CORE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/core/*Test.cpp)
  catkin_add_gtest(kinect_vo_core_tests test/core/test_main.cpp ${CORE_TESTS})
  if(TARGET kinect_vo_core_tests)
    target_link_libraries(kinect_vo_core_tests kinect_vo_core)
  endif()
endif()

if(CATKIN_ENABLE_TESTING)
  # The evaluation tool's tests (pure Python, no ROS).
  catkin_run_tests_target(pytest evaluate pytest-evaluate.xml
    COMMAND "/usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test/python --junitxml=${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-evaluate.xml"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endif()
