// Errors that name where they happened: file:line:column and what was expected.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace mimic {

// Any failure of the method or its files. what() is one readable line.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A problem at a place in a file. what() is "file:line:column: message" (column 0 means the whole
// line, line 0 the whole file).
class ParseError : public Error {
 public:
  ParseError(std::string file, std::size_t line, std::size_t column, std::string message);
  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  std::size_t column() const { return column_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  std::size_t line_;
  std::size_t column_;
  std::string message_;
};

}  // namespace mimic
