cmake_minimum_required(VERSION 3.25)
project(mimic VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MIMIC_WERROR "Treat warnings as errors" OFF)
option(MIMIC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# ThreadSanitizer for the elements, the plugin and the element tests only (make test-tsan): the
# rest (core, hw) is built as in the Release build, from the same compiler cache.
option(MIMIC_TSAN "Build the elements and their tests with ThreadSanitizer" OFF)
option(MIMIC_BUILD_TESTS "Build the tests" ON)
option(MIMIC_BUILD_BENCH "Build the benchmarks" ON)
option(MIMIC_FUZZ "Build the libFuzzer targets (clang; make fuzz)" OFF)

include(GNUInstallDirs)

# ccache when installed (make deps installs it): the Makefile sets CCACHE_BASEDIR to the checkout, so
# clean clones and other work trees on one machine share one cache outside the clone.
option(MIMIC_CCACHE "Compile through ccache when it is installed" ON)
find_program(MIMIC_CCACHE_PROGRAM ccache)
if(MIMIC_CCACHE AND MIMIC_CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${MIMIC_CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${MIMIC_CCACHE_PROGRAM})
endif()

# Everything lands where the README says: build/bin/mimic and
# build/lib/gstreamer-1.0/libgstmimic.so.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(MIMIC_PLUGIN_DIR ${CMAKE_BINARY_DIR}/lib/gstreamer-1.0)

add_library(mimic_warnings INTERFACE)
target_compile_options(mimic_warnings INTERFACE -Wall -Wextra $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
                                                $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor>
                                                -Wcast-align -Wformat=2
                                                # GCC 12 false positive on std::string (PR 105651)
                                                $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
if(MIMIC_WERROR)
  target_compile_options(mimic_warnings INTERFACE -Werror)
endif()
if(MIMIC_FUZZ)
  # Everything instrumented for libFuzzer's coverage and checked by ASan and UBSan; only the fuzz
  # targets (tests/fuzz/) link the fuzzer's main.
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MIMIC_FUZZ needs clang (make fuzz sets CC=clang CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MIMIC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # GCC's -Wmaybe-uninitialized is unreliable under the sanitizers (its manual says so): with
  # ASan it fires inside libstdc++'s std::regex (std::function moves), which -Werror turns fatal.
  add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
endif()

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# OpenCV: only core, imgproc and imgcodecs. Debian's CMake config for OpenCV comes with libopencv-dev,
# which pulls in every module (Qt, VTK, ...); the three -dev packages we need ship headers and libraries
# but no config, so locate them directly.
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(m core imgproc imgcodecs)
  find_library(OPENCV_${m}_LIBRARY opencv_${m} REQUIRED)
  add_library(opencv_${m} UNKNOWN IMPORTED)
  set_target_properties(opencv_${m} PROPERTIES IMPORTED_LOCATION ${OPENCV_${m}_LIBRARY}
                        INTERFACE_SYSTEM_INCLUDE_DIRECTORIES ${OPENCV_INCLUDE_DIR}
                        INTERFACE_INCLUDE_DIRECTORIES ${OPENCV_INCLUDE_DIR})
endforeach()
find_package(yaml-cpp REQUIRED)
pkg_check_modules(GST REQUIRED IMPORTED_TARGET gstreamer-1.0>=1.20 gstreamer-base-1.0 gstreamer-video-1.0)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

# Data shipped outside the repository (../shared); tests skip when it is absent.
set(MIMIC_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the checkout")

# The base library (base/): standard library only; core and hw both link it.
add_subdirectory(base)
add_subdirectory(core)
add_subdirectory(hw)
add_subdirectory(elements)
add_subdirectory(pipelines)

if(MIMIC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MIMIC_BUILD_BENCH)
  add_subdirectory(tests/bench)
endif()
