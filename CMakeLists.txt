cmake_minimum_required(VERSION 3.18)
project(semm VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(SEMM_BUILD_TESTS "Build the doctest suite" ON)
option(SEMM_BUILD_EXAMPLES "Build examples/ in-tree" ON)
option(SEMM_BUILD_BENCH "Build benchmark programs" ON)

find_package(OpenCL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs photo videoio highgui)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenEXR REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
option(SEMM_WITH_MPI "Data-parallel training with MPI (on when found)" ON)
if(SEMM_WITH_MPI)
  find_package(MPI COMPONENTS CXX)
endif()

# --- kernels: cl/*.cl embedded as strings -------------------------------------------------
file(GLOB SEMM_CL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cl/*.cl)
set(SEMM_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_kernels.cpp)
add_custom_command(
  OUTPUT ${SEMM_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SEMM_EMBEDDED} -DSRC_DIR=${CMAKE_CURRENT_SOURCE_DIR}/cl
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${SEMM_CL_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels")

# --- the library ----------------------------------------------------------------------------
file(GLOB SEMM_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/host/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/semm/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/preprocess/*.cpp)
file(GLOB SEMM_HEADERS CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/host/*.h
  ${CMAKE_CURRENT_SOURCE_DIR}/semm/*.h
  ${CMAKE_CURRENT_SOURCE_DIR}/preprocess/*.h)

add_library(semm ${SEMM_SOURCES} ${SEMM_EMBEDDED})
add_library(semm::semm ALIAS semm)
# the host RNG mirror must round exactly like cl/rng.cl (no FMA contraction)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/host/rng.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_compile_definitions(semm PUBLIC CL_TARGET_OPENCL_VERSION=120)
target_compile_options(semm PRIVATE -Wall -Wextra -Wno-unused-parameter -Wno-deprecated-declarations)
target_include_directories(semm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include/semm>)
target_link_libraries(semm PUBLIC OpenCL::OpenCL ${OpenCV_LIBS} Eigen3::Eigen OpenEXR::OpenEXR Threads::Threads)
target_link_libraries(semm PRIVATE nlohmann_json::nlohmann_json)
if(SEMM_WITH_MPI AND MPI_CXX_FOUND)
  target_link_libraries(semm PUBLIC MPI::MPI_CXX)
  target_compile_definitions(semm PUBLIC SEMM_HAVE_MPI=1)
  message(STATUS "semm: MPI data-parallel training enabled (${MPI_CXX_LIBRARIES})")
  set(SEMM_EXPORT_MPI ON)
else()
  message(STATUS "semm: built without MPI")
  set(SEMM_EXPORT_MPI OFF)
endif()
target_include_directories(semm PUBLIC ${OpenCV_INCLUDE_DIRS})

# --- install + exported package: find_package(semm) / semm::semm -----------------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
foreach(h ${SEMM_HEADERS})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${h})
  get_filename_component(dir ${rel} DIRECTORY)
  install(FILES ${h} DESTINATION include/semm/${dir})
endforeach()
install(TARGETS semm EXPORT semmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT semmTargets NAMESPACE semm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/semm)
configure_package_config_file(cmake/semmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/semmConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/semm)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/semmConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/semmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/semmConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/semm)

# ../shared (fixtures, sample data) is optional: tests skip with a message without it.
get_filename_component(SEMM_SHARED_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../shared ABSOLUTE)

if(SEMM_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(SEMM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SEMM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
