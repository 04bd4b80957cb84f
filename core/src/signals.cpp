// SIGINT/SIGTERM -> a flag polled by long jobs (signals.hpp).
#include "pdma/core/signals.hpp"

#include <signal.h>

#include <atomic>
#include <csignal>

namespace pdma {

namespace {
std::atomic<bool> g_stop{false};
volatile std::sig_atomic_t g_signal = 0;
struct sigaction g_old_int {}, g_old_term {};

extern "C" void pdma_on_stop_signal(int sig) {
  g_signal = sig;
  g_stop.store(true);
  // A second signal of the same kind terminates at once (the run stays resumable: parts are atomic).
  std::signal(sig, SIG_DFL);
}
}  // namespace

StopOnSignals::StopOnSignals() {
  g_stop.store(false);
  g_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = pdma_on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
}

StopOnSignals::~StopOnSignals() {
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

const std::atomic<bool>* StopOnSignals::flag() const noexcept { return &g_stop; }
int StopOnSignals::signal() const noexcept { return static_cast<int>(g_signal); }

}  // namespace pdma
