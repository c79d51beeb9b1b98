include(GoogleTest)
file(GLOB RETRACE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(NOT RETRACE_BUILD_SIM)
  list(FILTER RETRACE_TEST_SOURCES EXCLUDE REGEX "test_sim_.*")
endif()
add_executable(retrace_tests ${RETRACE_TEST_SOURCES})
target_link_libraries(retrace_tests PRIVATE retrace_all retrace_methods GTest::gtest_main)
if(RETRACE_BUILD_SIM)
  target_link_libraries(retrace_tests PRIVATE retrace_sim retrace_fuzz_entries retrace_bench_report)
endif()
# Real camera data lives beside the repository when present; tests skip cleanly without it.
get_filename_component(RETRACE_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
target_compile_definitions(retrace_tests PRIVATE
  RETRACE_SHARED_DATA="${RETRACE_SHARED_DATA}"
  RETRACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Scratch files go to a folder of this build tree (TMPDIR), named per test process as well
# (support/scratch.hpp, mktemp in the scripts), so that two builds testing at once never meet.
set(RETRACE_TEST_TMPDIR "${CMAKE_CURRENT_BINARY_DIR}/tmp")
file(MAKE_DIRECTORY "${RETRACE_TEST_TMPDIR}")
# (ENVIRONMENT_MODIFICATION: gtest_discover_tests flattens a list-valued ENVIRONMENT.)
# Whole closed-loop drives (teach and repeat in the simulator) and the cross-season feature and
# place-recognition comparisons (AKAZE on 202 real images, 4 vocabularies and frontends on 337)
# are labelled `slow`: .ci/run leaves them out of its
# sanitizer phase (see there), every other run has them.
gtest_discover_tests(retrace_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-ClosedLoop.*:CrossSeason.*" PROPERTIES
                     ENVIRONMENT "EGL_PLATFORM=surfaceless"
                     ENVIRONMENT_MODIFICATION "TMPDIR=set:${RETRACE_TEST_TMPDIR}")
if(RETRACE_BUILD_SIM)
  gtest_discover_tests(retrace_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "ClosedLoop.*" PROPERTIES
                       LABELS slow
                       ENVIRONMENT "EGL_PLATFORM=surfaceless"
                       ENVIRONMENT_MODIFICATION "TMPDIR=set:${RETRACE_TEST_TMPDIR}")
endif()
gtest_discover_tests(retrace_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "CrossSeason.*" PROPERTIES
                     LABELS slow
                     ENVIRONMENT_MODIFICATION "TMPDIR=set:${RETRACE_TEST_TMPDIR}")
set(RETRACE_TEST_ENV "EGL_PLATFORM=surfaceless;TMPDIR=${RETRACE_TEST_TMPDIR}")

if(RETRACE_BUILD_SIM)
  add_test(NAME cli.smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_smoke.sh $<TARGET_FILE:retrace>)
  set_tests_properties(cli.smoke PROPERTIES ENVIRONMENT "${RETRACE_TEST_ENV}" TIMEOUT 300)
  add_test(NAME cli.hardening COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_hardening.sh $<TARGET_FILE:retrace>)
  set_tests_properties(cli.hardening PROPERTIES ENVIRONMENT "${RETRACE_TEST_ENV}" TIMEOUT 300)
  # Output safety: crafted outputs (devices, inputs, non-empty folders, a full disk) refused
  # with nothing changed or left behind.
  add_test(NAME cli.outputs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_outputs.sh $<TARGET_FILE:retrace>)
  set_tests_properties(cli.outputs PROPERTIES ENVIRONMENT "${RETRACE_TEST_ENV}" TIMEOUT 600)
  # kill -9 at random moments of the writing commands, 3 each (scripts/kill_test.sh: 20 by hand);
  # a minute of simulated drives, so `slow` like them.
  add_test(NAME cli.kill COMMAND ${PROJECT_SOURCE_DIR}/scripts/kill_test.sh 3 $<TARGET_FILE:retrace>)
  set_tests_properties(cli.kill PROPERTIES ENVIRONMENT "${RETRACE_TEST_ENV}" TIMEOUT 600
                       LABELS slow)
endif()

# The crafted-input suite: hostile run directories, calibrations, images, maps, vocabularies,
# scenarios, configs, importer sources and options, outputs; exit code, message, peak RSS and
# nothing changed or left behind for each (crafted/crafted_inputs.cpp).
find_package(ZLIB REQUIRED)
add_executable(retrace_crafted crafted/crafted_inputs.cpp)
target_link_libraries(retrace_crafted PRIVATE retrace_all ZLIB::ZLIB)
if(RETRACE_BUILD_SIM)
  # Under the sanitizers peak RSS is reported, not checked (ASan's allocator and shadow).
  set(RETRACE_CRAFTED_FLAGS "")
  if(RETRACE_SANITIZE)
    set(RETRACE_CRAFTED_FLAGS "--sanitized")
  endif()
  add_test(NAME cli.crafted
    COMMAND retrace_crafted ${RETRACE_CRAFTED_FLAGS} $<TARGET_FILE:retrace> ${PROJECT_SOURCE_DIR})
  set_tests_properties(cli.crafted PROPERTIES ENVIRONMENT "${RETRACE_TEST_ENV}" TIMEOUT 1800)
endif()

# Real-data acceptance of import -> teach -> repeat (skipped when ../shared/data is absent).
add_test(NAME cli.kitti_repeat
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kitti_repeat.sh $<TARGET_FILE:retrace> ${RETRACE_SHARED_DATA})
set_tests_properties(cli.kitti_repeat PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
                     ENVIRONMENT "TMPDIR=${RETRACE_TEST_TMPDIR}")

# The installed package: install into a temporary prefix, and a program outside the project
# finds it (find_package(retrace)), builds against it and runs. Not under the sanitizers: the
# consumer is built without them.
if(NOT RETRACE_SANITIZE AND NOT RETRACE_BUILD_FUZZ)
  add_test(NAME install.find_package
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(install.find_package PROPERTIES TIMEOUT 600
                       ENVIRONMENT "TMPDIR=${RETRACE_TEST_TMPDIR}")
endif()
