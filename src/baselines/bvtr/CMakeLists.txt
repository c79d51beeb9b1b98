# BVTR (Dall'Osto, Fischer, Milford, IROS 2021): image-correlation teach and repeat.
add_library(retrace_bvtr bvtr.cpp bvtr_method.cpp)
add_library(retrace::bvtr ALIAS retrace_bvtr)
target_include_directories(retrace_bvtr PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(retrace_bvtr PUBLIC retrace_core)
