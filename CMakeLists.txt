cmake_minimum_required(VERSION 3.10)
project(kinect_vo_bringup)

find_package(catkin REQUIRED)
catkin_package()

install(DIRECTORY bags launch rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
  PATTERN "*.py" EXCLUDE
  PATTERN "NOTES.md" EXCLUDE)
catkin_install_python(PROGRAMS launch/run_recorder.py bags/tum_to_bag.py bags/make_sample.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(PROGRAMS test/run_demo.sh test/benchmark_graph.sh DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/test)

if(CATKIN_ENABLE_TESTING)
  # Regression tests on real Kinect sequences: they run the built tools, so they need every package built.
  set(_results ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-regression.xml)
  catkin_run_tests_target(pytest regression pytest-regression.xml
    COMMAND "/usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test/regression ${CMAKE_CURRENT_SOURCE_DIR}/test/fault_injection ${CMAKE_CURRENT_SOURCE_DIR}/test/sim --junitxml=${_results}"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

  # Every package's libFuzzer targets (*/test/fuzz/*_fuzzer.build, ASan + UBSan): a short pass that replays
  # the committed seed corpora and runs a few thousand more inputs each. The campaign is
  # test/fuzz/run_fuzzers.sh --campaign (not a test: it runs for up to 10 minutes per target).
  find_program(KINECT_VO_CLANGXX clang++)
  if(KINECT_VO_CLANGXX)
    # run_tests.py runs each COMMAND argument as its own shell line: keep it one string.
    catkin_run_tests_target(fuzz ci fuzz-ci.xml
      COMMAND "env CXX=${KINECT_VO_CLANGXX} KINECT_VO_WS=${CATKIN_DEVEL_PREFIX}/.. ${CMAKE_CURRENT_SOURCE_DIR}/test/fuzz/run_fuzzers.sh --ci --junit ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/fuzz-ci.xml")
  elseif(CI)  # -DCI=ON from ./setup.sh when CI=true
    message(FATAL_ERROR "clang++ not found: CI must run the fuzz targets (Debian: clang libclang-rt-14-dev)")
  else()
    message(WARNING "clang++ not found: the fuzz test is not registered (Debian: clang libclang-rt-14-dev)")
  endif()

  # One C++ style (.clang-format at the root): every tracked C++ file as clang-format leaves it.
  find_program(KINECT_VO_CLANG_FORMAT clang-format)
  if(KINECT_VO_CLANG_FORMAT)
    catkin_run_tests_target(pytest style pytest-style.xml
      COMMAND "/usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test/style --junitxml=${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-style.xml"
      WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  elseif(CI)
    message(FATAL_ERROR "clang-format not found: CI must check the C++ format (Debian: clang-format)")
  else()
    message(WARNING "clang-format not found: the format check is not registered (Debian: clang-format)")
  endif()

  # The gate's own checks (count_results.py, check_result_names.py) on cases with a known answer.
  catkin_run_tests_target(pytest gate pytest-gate.xml
    COMMAND "/usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test/gate --junitxml=${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-gate.xml"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

  # The nodelet graph on the sample bag (accuracy, rates, zero-copy, TF, services): one rostest per file.
  # Tests of the map server's outputs are named *_map.test and run only when the octomap_sink package is there.
  find_package(rostest REQUIRED)
  file(GLOB GRAPH_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/rostest/*.test)
  foreach(t ${GRAPH_TESTS})
    if(t MATCHES "_map\\.test$" AND NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/octomap_sink/package.xml)
      if(CI)
        message(FATAL_ERROR "kinect_vo_bringup: octomap_sink not found: ${t} would not run")
      endif()
      message(STATUS "kinect_vo_bringup: octomap_sink not found, skipping ${t}")
    else()
      add_rostest(${t})
    endif()
  endforeach()
endif()
