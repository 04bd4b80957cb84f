// `pdma generate`: builds a Monte Carlo dataset of optimally pinned degraded topologies (docs/formats.md).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "pdma/core/signals.hpp"
#include "pdma/generator/generate.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::generate_cmd {

struct GenerateArgs {
  std::string config;
  std::string out;
  int threads = 0;
  bool resume = false;
  bool force = false;
  bool quiet = false;
};

std::string clock_text(double s) {
  if (!(s >= 0) || !std::isfinite(s)) return "--:--";
  const auto t = static_cast<long long>(s + 0.5);
  char buf[32];
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", t / 3600, (t / 60) % 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%lld:%02lld", t / 60, t % 60);
  return buf;
}

void run(const GenerateArgs& a) {
  using namespace pdma::generator;
  const GeneratorConfig config = read_config_file(a.config);
  StopOnSignals signals;
  RunOptions opt;
  opt.out = a.out;
  opt.threads = a.threads;
  opt.resume = a.resume;
  opt.force = a.force;
  opt.stop = signals.flag();
  const bool tty = isatty(STDERR_FILENO) != 0;
  if (!a.quiet) {
    opt.progress_interval_s = tty ? 0.25 : 10.0;
    opt.on_progress = [tty](const Progress& p) {
      const double frac = p.n_topologies > 0 ? static_cast<double>(p.topologies_done) / p.n_topologies : 1.0;
      char line[256];
      if (tty) {
        constexpr int kWidth = 30;
        const int filled = static_cast<int>(frac * kWidth);
        std::string bar(static_cast<std::size_t>(filled), '#');
        bar.resize(kWidth, '.');
        std::snprintf(line, sizeof line, "\r[%s] %5.1f%%  %lld samples  %.0f samples/s  ETA %s   ", bar.c_str(),
                      100.0 * frac, static_cast<long long>(p.samples_done), p.samples_per_s,
                      clock_text(p.eta_s).c_str());
      } else {
        std::snprintf(line, sizeof line,
                      "generate: %lld/%lld topologies (%.1f%%), %lld samples, %.0f samples/s, ETA %s\n",
                      static_cast<long long>(p.topologies_done), static_cast<long long>(p.n_topologies),
                      100.0 * frac, static_cast<long long>(p.samples_done), p.samples_per_s,
                      clock_text(p.eta_s).c_str());
      }
      std::cerr << line << std::flush;
    };
  }
  const RunSummary s = run_generation(config, opt);
  if (!a.quiet && tty && s.rank == 0) std::cerr << "\n";
  if (s.rank != 0) return;
  if (s.interrupted) {
    std::cerr << "pdma: generate: stopped by signal after a complete chunk (" << s.topologies_done << " of "
              << config.n_topologies << " topologies); continue with --resume\n";
    pdma::cli::set_exit_code(128 + (signals.signal() > 0 ? signals.signal() : 2));
  }
  const nlohmann::json j = {{"out", a.out},
                            {"samples", s.samples},
                            {"samples_this_run", s.samples_this_run},
                            {"duplicates_dropped", s.duplicates_dropped},
                            {"topologies_done", s.topologies_done},
                            {"seconds", s.seconds},
                            {"samples_per_s", s.samples_per_s},
                            {"complete", s.complete},
                            {"interrupted", s.interrupted},
                            {"already_complete", s.already_complete},
                            {"threads", s.threads},
                            {"ranks", s.ranks},
                            {"content_hash", s.content_hash}};
  std::cout << j.dump() << std::endl;
}

const pdma::cli::Registration reg{"generate", [](CLI::App& app) {
  auto args = std::make_shared<GenerateArgs>();
  auto* sub = app.add_subcommand("generate",
                                 "Monte Carlo dataset: random topologies, their disruption paths, optimal pinning "
                                 "labels (HDF5, resumable; under mpirun the topologies are shared among ranks)");
  sub->add_option("--config", args->config, "dataset config (JSON, see docs/formats.md)")->required();
  sub->add_option("--out", args->out, "dataset file to write (HDF5)")->required();
  sub->add_option("--threads", args->threads, "OpenMP threads per process (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  auto* resume = sub->add_flag("--resume", args->resume, "continue an interrupted run of the same config");
  auto* force = sub->add_flag("--force", args->force, "overwrite an existing file and start over");
  resume->excludes(force);
  sub->add_flag("--quiet", args->quiet, "no progress output (the JSON summary line is still printed)");
  sub->callback([args] { run(*args); });
}};

}  // namespace pdma::cli::generate_cmd
