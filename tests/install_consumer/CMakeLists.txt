# A program outside the project that uses the installed library (tests/install_consumer.sh).
cmake_minimum_required(VERSION 3.22)
project(retrace_consumer LANGUAGES CXX)
find_package(retrace 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE retrace::retrace)
target_compile_definitions(consumer PRIVATE VOCABULARY="${retrace_VOCABULARY}")
