# Hardware layer tests.
# test_hw_protocols: the pure encoders/decoders, byte for byte (no USB).
mimic_test(NAME test_hw_protocols SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_hw_protocols.cpp
           LIBS mimic_hw LABELS hw)
