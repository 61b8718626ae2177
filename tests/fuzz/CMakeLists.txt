# Fuzz targets for every parser of outside input (tests/fuzz/README.md).
#
# Normal builds (make test, make test-sanitize): each target is linked with replay_main.cpp and a
# CTest test feeds it every kept input once: the seeds and every regression case in
# tests/fuzz/corpus/TARGET/. Under make test-sanitize that replay runs under ASan and UBSan.
#
# MIMIC_FUZZ=ON (make fuzz, clang): the same targets linked with libFuzzer (-fsanitize=fuzzer), the
# whole build instrumented (see the top-level CMakeLists.txt); tests/fuzz/run.sh runs them.
set(MIMIC_FUZZ_TARGETS marker_csv model lda_state pipeline profiles layout ranges payloads)
set(MIMIC_FUZZ_LIBS_marker_csv mimic_core)
set(MIMIC_FUZZ_LIBS_model mimic_core)
set(MIMIC_FUZZ_LIBS_lda_state mimic_core)
set(MIMIC_FUZZ_LIBS_pipeline mimic_pipelines)
set(MIMIC_FUZZ_LIBS_profiles mimic_core)
set(MIMIC_FUZZ_LIBS_layout mimic_core)
set(MIMIC_FUZZ_LIBS_ranges mimic_core)
set(MIMIC_FUZZ_LIBS_payloads mimic_core PkgConfig::GST)
# The payload target needs only elements/streams.cpp (caps, payloads, metas), not every element.
set(MIMIC_FUZZ_SOURCES_payloads ${CMAKE_SOURCE_DIR}/elements/streams.cpp)

if(MIMIC_FUZZ)
  add_custom_target(fuzz_all)
  foreach(t ${MIMIC_FUZZ_TARGETS})
    add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp ${MIMIC_FUZZ_SOURCES_${t}})
    target_link_libraries(fuzz_${t} PRIVATE ${MIMIC_FUZZ_LIBS_${t}} mimic_warnings)
    target_compile_definitions(fuzz_${t} PRIVATE MIMIC_LIBFUZZER)
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzz_all fuzz_${t})
  endforeach()
else()
  foreach(t ${MIMIC_FUZZ_TARGETS})
    add_executable(replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp
                               ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp ${MIMIC_FUZZ_SOURCES_${t}})
    target_link_libraries(replay_${t} PRIVATE ${MIMIC_FUZZ_LIBS_${t}} mimic_warnings)
    add_test(NAME fuzz_replay.${t}
             COMMAND replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
    set_tests_properties(fuzz_replay.${t} PROPERTIES LABELS fuzz)
  endforeach()
endif()

# The seed writer (run by hand: build/bin/fuzz_make_seeds tests/fuzz/corpus).
if(NOT MIMIC_FUZZ)
  add_executable(fuzz_make_seeds ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.cpp)
  target_link_libraries(fuzz_make_seeds PRIVATE mimic_core mimic_warnings)
endif()
