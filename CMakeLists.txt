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
option(GLINT_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer (scripts/sanitize)" OFF)
option(GLINT_FUZZ "Build only the libFuzzer harnesses of fuzz/ and what they need (clang; scripts/fuzz)" OFF)
option(GLINT_TSAN "Build everything with ThreadSanitizer (scripts/tsan)" OFF)

if(GLINT_TSAN AND (GLINT_SANITIZE OR GLINT_FUZZ))
  message(FATAL_ERROR "GLINT_TSAN cannot be combined with GLINT_SANITIZE or GLINT_FUZZ (ThreadSanitizer "
                      "and AddressSanitizer cannot share a process): configure a separate build directory")
endif()
if(GLINT_TSAN)
  add_compile_options(-fsanitize=thread -g -O1 -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

if(GLINT_SANITIZE OR GLINT_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  # Eigen takes glibc's malloc as 16-byte aligned except under ASan (__SANITIZE_ADDRESS__), where it
  # hands out blocks offset into its own over-allocation. The prebuilt libceres.a is not sanitized
  # and frees with plain free(): Eigen code instantiated in our objects and in Ceres's (the covariance's
  # dynamic matrices) then freed a pointer malloc never returned (ASan bad-free, session 17). ASan's
  # malloc is 16-byte aligned on x86-64 too, so both sides use plain malloc/free, as unsanitized.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(GLINT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "GLINT_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(Threads REQUIRED)
  find_package(PkgConfig REQUIRED)
  include(cmake/GlintHelpers.cmake)
  add_subdirectory(core)
  add_subdirectory(fuzz)
  return()
endif()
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
# ZeroMQ (libzmq3-dev, with cppzmq-dev's zmq.hpp): the capture nodes' transport.
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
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

# Layer order (README, Layout): core < geometry < capture < calibration, reconstruct, nodes < predict < live < studio < apps.
add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(capture)
add_subdirectory(nodes)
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
