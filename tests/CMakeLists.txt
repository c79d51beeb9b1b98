include(GoogleTest)
file(GLOB RETRACE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(NOT RETRACE_BUILD_SIM)
  list(FILTER RETRACE_TEST_SOURCES EXCLUDE REGEX "test_sim_.*")
endif()
add_executable(retrace_tests ${RETRACE_TEST_SOURCES})
target_link_libraries(retrace_tests PRIVATE retrace_core retrace_bvtr GTest::gtest_main)
if(RETRACE_BUILD_SIM)
  target_link_libraries(retrace_tests PRIVATE retrace_sim retrace_fuzz_entries)
endif()
# Real camera data lives beside the repository when present; tests skip cleanly without it.
get_filename_component(RETRACE_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
target_compile_definitions(retrace_tests PRIVATE
  RETRACE_SHARED_DATA="${RETRACE_SHARED_DATA}"
  RETRACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(retrace_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "EGL_PLATFORM=surfaceless")

if(RETRACE_BUILD_SIM)
  add_test(NAME cli.smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_smoke.sh $<TARGET_FILE:retrace>)
  set_tests_properties(cli.smoke PROPERTIES ENVIRONMENT "EGL_PLATFORM=surfaceless" TIMEOUT 300)
  add_test(NAME cli.hardening COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_hardening.sh $<TARGET_FILE:retrace>)
  set_tests_properties(cli.hardening PROPERTIES ENVIRONMENT "EGL_PLATFORM=surfaceless" TIMEOUT 300)
endif()

# Real-data acceptance of import -> teach -> repeat (skipped when ../shared/data is absent).
add_test(NAME cli.kitti_repeat
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kitti_repeat.sh $<TARGET_FILE:retrace> ${RETRACE_SHARED_DATA})
set_tests_properties(cli.kitti_repeat PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
