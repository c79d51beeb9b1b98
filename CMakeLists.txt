cmake_minimum_required(VERSION 3.22)
project(retrace VERSION 0.1.0 DESCRIPTION "Visual teach-and-repeat navigation on a topo-metric graph map" LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RETRACE_BUILD_SIM "Build the MuJoCo simulator and the sim commands" ON)
option(RETRACE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RETRACE_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(RETRACE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RETRACE_BUILD_ROS "Build the ROS 1 node (ros/) when the ROS 1 Debian packages are found" ON)
option(RETRACE_BUILD_FUZZ "Build the libFuzzer targets (clang; scripts/fuzz.sh)" OFF)
option(RETRACE_POPCNT "Use the CPU's popcount instruction (binary descriptor distances)" ON)
# A unity build compiles each target's sources in batches, so the heavy headers (Eigen, OpenCV,
# fmt, nlohmann-json, GoogleTest) are parsed and their templates instantiated once per batch
# rather than once per file: a clean build takes about half the time (README, Development).
# Turn it off for quick rebuilds of a single file while editing.
option(RETRACE_UNITY_BUILD "Compile each target's sources in batches (faster clean builds)" ON)
if(RETRACE_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# Project-wide options live on an interface target, never in global flags.
add_library(retrace_options INTERFACE)
target_compile_features(retrace_options INTERFACE cxx_std_20)
target_compile_options(retrace_options INTERFACE -Wall -Wextra)
# Hamming distances dominate BoW and matching; without POPCNT they fall back to bit tricks.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-mpopcnt RETRACE_HAS_MPOPCNT)
if(RETRACE_POPCNT AND RETRACE_HAS_MPOPCNT AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_options(retrace_options INTERFACE -mpopcnt)
endif()
if(RETRACE_SANITIZE)
  target_compile_options(retrace_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(retrace_options INTERFACE -fsanitize=address,undefined)
endif()
if(RETRACE_BUILD_FUZZ)
  # Coverage instrumentation for every library the fuzz targets link, plus ASan and UBSan.
  target_compile_options(retrace_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(retrace_options INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(src/retrace)
add_subdirectory(src/baselines)
add_subdirectory(src/methods)
if(RETRACE_BUILD_SIM)
  find_package(mujoco 2.2 REQUIRED)
  add_subdirectory(src/sim)
  add_subdirectory(fuzz)
endif()
if(RETRACE_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
# Before the CLI, which links ros/'s bag library when ros/ builds one (no directory changes
# another's targets); ros/ adds its own (ROS master) tests when the simulator is built too.
if(RETRACE_BUILD_ROS)
  add_subdirectory(ros)
endif()
add_subdirectory(src/cli)

if(RETRACE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(RETRACE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Install: the library's layers, their headers and the vocabulary, as a CMake package
# (find_package(retrace), tests/install_consumer). The programs are run from the build tree.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS retrace_core retrace_config retrace_vo retrace_io retrace_datasets retrace_viz
  retrace_all
  EXPORT retraceTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY src/retrace/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/retrace
  FILES_MATCHING PATTERN "*.hpp")
install(FILES data/vocab/default.rvoc DESTINATION ${CMAKE_INSTALL_DATADIR}/retrace/vocab)
set(RETRACE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/retrace)
install(EXPORT retraceTargets NAMESPACE retrace:: DESTINATION ${RETRACE_CMAKE_DIR})
configure_package_config_file(cmake/retraceConfig.cmake.in
  ${PROJECT_BINARY_DIR}/retraceConfig.cmake INSTALL_DESTINATION ${RETRACE_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/retraceConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/retraceConfig.cmake ${PROJECT_BINARY_DIR}/retraceConfigVersion.cmake
  DESTINATION ${RETRACE_CMAKE_DIR})
