cmake_minimum_required(VERSION 3.10)
project(kinect_vo_bringup)

find_package(catkin REQUIRED)
catkin_package()

install(DIRECTORY bags DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # Regression tests on real Kinect sequences: they run the built tools, so they need every package built.
  set(_results ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-regression.xml)
  catkin_run_tests_target(pytest regression pytest-regression.xml
    COMMAND "/usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test/regression --junitxml=${_results}"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endif()
