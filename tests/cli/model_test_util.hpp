// A model file of a given shape for the command's tests: `mimic run` and `mimic validate` read the
// models a pipeline starts from before anything starts (pipelines/spec/preflight.cpp). Declared
// here without the core headers, so that a test's `mimic(...)` (run_test_util.hpp) is not
// confused with the namespace mimic.
#pragma once

#include <filesystem>

namespace mimic_run_test {

// A model of the humanoid's layout with `frames` frames per sequence, learned from four made-up
// sequences of two classes M1 and M2 (the checks read only its shape and what it holds).
void make_model(const std::filesystem::path& path, int frames);

}  // namespace mimic_run_test
