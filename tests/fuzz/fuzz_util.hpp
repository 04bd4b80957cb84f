// Shared by the libFuzzer targets: the outcome classes of one input.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "pdma/core/error.hpp"

namespace pdma::fuzz {

/// A property the parser promises was broken: print it and abort (libFuzzer records the input).
[[noreturn]] inline void violated(const char* what) {
  std::fprintf(stderr, "pdma fuzz: property violated: %s\n", what);
  std::abort();
}

/// Runs `f`; an InputError or std::invalid_argument is a clean refusal (the CLI's exit 2). Any other exception
/// escapes, terminates the process and is reported by libFuzzer as a finding (the CLI would exit 1: "failed").
template <class F> void refusals_ok(F&& f) {
  try {
    f();
  } catch (const pdma::InputError&) {
  } catch (const std::invalid_argument&) {
  }
}

}  // namespace pdma::fuzz
