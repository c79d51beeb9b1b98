# The library, one target per layer; each links only the layers below it, so an include that
# crosses a layer the wrong way fails to link. None knows the simulator, the CLI or middleware.
#   core      common geometry features bow matching pnp map sensors teach repeat method
#   config    config structs from and to YAML, YAML files checked  (core, yaml-cpp)
#   vo        stereo visual odometry, the KITTI relative error   (core)
#   io        run directories, images, teach from a run directory (core)
#   datasets  KITTI, TUM RGB-D and EuRoC import into run dirs     (io, vo)
#   viz       canvas and map plots                                (core)
# retrace::retrace links them all.
function(retrace_layer name)
  cmake_parse_arguments(L "" "" "DIRS;PUBLIC;PRIVATE" ${ARGN})
  set(sources)
  foreach(dir ${L_DIRS})
    file(GLOB dir_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
    list(APPEND sources ${dir_sources})
  endforeach()
  add_library(retrace_${name} ${sources})
  add_library(retrace::${name} ALIAS retrace_${name})
  set_target_properties(retrace_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(retrace_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                                                    $<INSTALL_INTERFACE:include>)
  target_compile_features(retrace_${name} PUBLIC cxx_std_20)
  # The project's warnings and sanitizers for everything built here, not for installed users.
  target_link_libraries(retrace_${name} PUBLIC $<BUILD_INTERFACE:retrace_options> ${L_PUBLIC}
                                        PRIVATE ${L_PRIVATE})
endfunction()

# yaml-cpp is private to the core (its exception type is told apart in error messages): an
# algorithm header that includes it fails to build; reading configs is the config layer's.
retrace_layer(core DIRS common geometry features bow matching pnp map network sensors teach repeat method
  PUBLIC Eigen3::Eigen ${OpenCV_LIBS} spdlog::spdlog fmt::fmt
  PRIVATE nlohmann_json::nlohmann_json yaml-cpp)
retrace_layer(config DIRS config PUBLIC retrace_core yaml-cpp)
retrace_layer(vo DIRS vo PUBLIC retrace_core)
retrace_layer(io DIRS io PUBLIC retrace_core PRIVATE nlohmann_json::nlohmann_json)
retrace_layer(datasets DIRS datasets PUBLIC retrace_io retrace_vo retrace_config
  nlohmann_json::nlohmann_json)
retrace_layer(viz DIRS viz PUBLIC retrace_core)

add_library(retrace_all INTERFACE)
add_library(retrace::retrace ALIAS retrace_all)
set_target_properties(retrace_all PROPERTIES EXPORT_NAME retrace)
target_link_libraries(retrace_all INTERFACE retrace_core retrace_config retrace_vo retrace_io
                                            retrace_datasets retrace_viz)
