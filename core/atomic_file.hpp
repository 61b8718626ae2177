// Writing files so that a crash never leaves a half-written one: temp file in the same folder,
// fsync, rename over the target, fsync the folder.
#pragma once

#include <string>
#include <string_view>

namespace mimic {

// Throws mimic::Error naming the path and the system's reason.
void write_file_atomically(const std::string& path, std::string_view contents);

// Reads a whole file; throws mimic::Error naming the path when it cannot.
std::string read_file(const std::string& path);

}  // namespace mimic
