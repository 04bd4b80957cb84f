// The `pdma` command: one file per subcommand, each registering itself with a static Registration.
// Files here parse arguments and print; the work lives in the libraries.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace pdma::cli {

/// Adds one subcommand (with its options and callback) to the top-level app.
using Setup = std::function<void(CLI::App& app)>;

/// Registers a subcommand; define one `static const Registration` per subcommand file.
struct Registration {
  Registration(std::string name, Setup setup);
};

/// Sets the process exit code for a command that completes but reports failure (e.g. a check that found
/// mismatches: 1). Bad input is reported by throwing pdma::InputError (exit 2).
void set_exit_code(int code);

}  // namespace pdma::cli
