#include "base/error.hpp"

namespace mimic {

namespace {
std::string where(const std::string& file, std::size_t line, std::size_t column) {
  std::string s = file;
  if (line > 0) {
    s += ":" + std::to_string(line);
    if (column > 0) s += ":" + std::to_string(column);
  }
  return s;
}
}  // namespace

ParseError::ParseError(std::string file, std::size_t line, std::size_t column, std::string message)
    : Error(where(file, line, column) + ": " + message),
      file_(std::move(file)),
      line_(line),
      column_(column),
      message_(std::move(message)) {}

}  // namespace mimic
