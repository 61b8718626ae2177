# Benchmarks: built with the project, run by `make bench` (never by the tests).
file(GLOB MIMIC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${MIMIC_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE mimic_gst mimic_core mimic_hw mimic_warnings)
endforeach()
