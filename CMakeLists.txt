cmake_minimum_required(VERSION 3.22)
project(glint VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(GLINT_BUILD_TESTS "Build the GoogleTest suite" ON)
set(GLINT_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of real third-party recordings read by tests and benchmarks")

# Every dependency is a Debian package; nothing is downloaded at build time.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio features2d aruco)
find_package(Ceres 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
find_path(V4L2_INCLUDE_DIR linux/videodev2.h REQUIRED)
find_package(benchmark REQUIRED)
# civetweb (libcivetweb-dev): its CMake package also wants the civetweb server binary, so the library
# is found directly.
find_path(CIVETWEB_INCLUDE_DIR civetweb.h REQUIRED)
find_library(CIVETWEB_LIBRARY civetweb REQUIRED)
add_library(civetweb::civetweb UNKNOWN IMPORTED)
set_target_properties(civetweb::civetweb PROPERTIES IMPORTED_LOCATION ${CIVETWEB_LIBRARY}
  INTERFACE_INCLUDE_DIRECTORIES ${CIVETWEB_INCLUDE_DIR})

include(cmake/GlintHelpers.cmake)

# Layer order (DESIGN.md): core < capture, calibration < reconstruct < predict < live < studio < apps.
add_subdirectory(core)
add_subdirectory(capture)
add_subdirectory(calibration)
add_subdirectory(reconstruct)
add_subdirectory(predict)
add_subdirectory(live)
add_subdirectory(studio)
add_subdirectory(apps)

if(GLINT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
