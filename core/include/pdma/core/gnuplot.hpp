// gnuplot as an external program: the one way pdma runs it (figures of `pdma modes --plot`, `pdma plot` and the
// pipeline). gnuplot is started directly (posix_spawn, no shell), its stdout discarded and its stderr kept for the
// error message.
#pragma once

#include <filesystem>
#include <string>

namespace pdma {

/// The gnuplot executable on PATH; throws std::runtime_error saying how to install it when there is none.
std::filesystem::path find_gnuplot();

/// Runs `gnuplot script`; throws std::runtime_error with gnuplot's stderr when it cannot start or fails.
void run_gnuplot(const std::filesystem::path& script);

/// `p` as a gnuplot single-quoted string ('...', a quote doubled).
std::string gnuplot_quoted(const std::filesystem::path& p);

}  // namespace pdma
