// Cooperative stop on SIGINT/SIGTERM for long jobs (generate, train, simulate, pipeline): the first signal sets a
// flag that the job polls at its next safe point; a second one of the same kind terminates at once.
#pragma once

#include <atomic>

namespace pdma {

/// Installs SIGINT/SIGTERM handlers that set a flag (restored on destruction): a long run stops after its chunk.
class StopOnSignals {
 public:
  StopOnSignals();
  ~StopOnSignals();
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;
  /// The flag to pass as RunOptions::stop.
  const std::atomic<bool>* flag() const noexcept;
  /// The signal that set the flag (0 if none).
  int signal() const noexcept;
};

}  // namespace pdma
