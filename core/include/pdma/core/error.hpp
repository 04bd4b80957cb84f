// pdma's error types. Libraries throw; only the CLI turns them into exit codes.
#pragma once

#include <stdexcept>
#include <string>

namespace pdma {

/// Bad input from a user: a file, a field or a value that pdma refuses. The CLI exits with code 2 and prints
/// the message, which names the file, the field and what was expected.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace pdma
