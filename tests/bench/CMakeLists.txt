# Benchmarks: built with the project, run by `make bench` (never by the tests).
file(GLOB MIMIC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${MIMIC_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE mimic_gst mimic_core mimic_hw mimic_warnings)
endforeach()
# bench_servo also drives an emulated Maestro when the test emulator (tests/hw) is built.
if(TARGET bench_servo)
  target_compile_definitions(bench_servo PRIVATE MIMIC_BENCH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  if(TARGET mimic_usb_emulator)
    target_link_libraries(bench_servo PRIVATE mimic_usb_emulator)
    target_compile_definitions(bench_servo PRIVATE MIMIC_HAVE_USB_EMULATOR)
  endif()
endif()
# bench_capture renders MSR Action3D takes (the data set beside the checkout) and writes PNGs.
if(TARGET bench_capture)
  target_compile_definitions(bench_capture PRIVATE MIMIC_SHARED_DIR="${MIMIC_SHARED_DIR}"
                                                   MIMIC_BENCH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_link_libraries(bench_capture PRIVATE opencv_imgcodecs)
endif()
# bench_warp uses Google Benchmark (Debian libbenchmark-dev, in the Makefile's PACKAGES) and reads
# MSR Action3D beside the checkout.
if(TARGET bench_warp)
  find_package(benchmark REQUIRED)
  target_link_libraries(bench_warp PRIVATE benchmark::benchmark)
  target_compile_definitions(bench_warp PRIVATE MIMIC_SHARED_DIR="${MIMIC_SHARED_DIR}")
endif()
