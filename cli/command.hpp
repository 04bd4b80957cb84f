// The `pdma` command: one file per subcommand, each registering itself with a static Registration.
// Files here parse arguments and print; the work lives in the libraries.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "pdma/infer/decide.hpp"

namespace pdma::cli {

/// Adds one subcommand (with its options and callback) to the top-level app.
using Setup = std::function<void(CLI::App& app)>;

/// Registers a subcommand; define one `static const Registration` per subcommand file.
struct Registration {
  Registration(std::string name, Setup setup);
};

/// The certified decoder's searches as options of a subcommand (pdma decide --model, pdma evaluate); the ones not
/// given keep infer::DecideOptions' defaults (for the rank windows: by the model's N).
struct DecoderArgs {
  int search_budget = -1, rate_candidates = -1, exchange_pairs = -1, rate_swaps = -1;  // -1: not given
  double swap_min_gain = -1.0;                                                          // -1: not given

  void add_to(CLI::App* sub) {
    const infer::DecideOptions d;
    sub->add_option("--search-budget", search_budget,
                    "Certified decoding: extra Cholesky checks for the score-guided cardinality search (0 = off; "
                    "default 128 up to 16 agents, 0 beyond)")
        ->check(CLI::Range(0, 1000000));
    sub->add_option("--rate-candidates", rate_candidates,
                    "Certified decoding: other sets of the same cardinality tried for a larger lambda_min (0 = off; "
                    "default 12 up to 16 agents, 0 beyond)")
        ->check(CLI::Range(0, 1000000));
    sub->add_option("--exchange-pairs", exchange_pairs,
                    "Certified decoding past 16 agents: pin pairs examined by the exchange search (0 = off; default " +
                        std::to_string(d.exchange_pairs) + ")")
        ->check(CLI::Range(0, 1000000));
    sub->add_option("--rate-swaps", rate_swaps,
                    "Certified decoding past 16 agents: swaps raising lambda_min after the rate search (0 = off; "
                    "default " + std::to_string(d.rate_swaps) + ")")
        ->check(CLI::Range(0, 1000000));
    sub->add_option("--swap-min-gain", swap_min_gain,
                    "Certified decoding past 16 agents: the swaps end after one that raised lambda_min by less than "
                    "this fraction (0 = no such stop; default " + std::to_string(d.swap_min_gain) + ")")
        ->check(CLI::Range(0.0, 0.999999));
  }
  bool given() const noexcept {
    return search_budget >= 0 || rate_candidates >= 0 || exchange_pairs >= 0 || rate_swaps >= 0 ||
           swap_min_gain >= 0.0;
  }
  void apply(infer::DecideOptions& o) const {
    if (search_budget >= 0) o.search_budget = search_budget;
    if (rate_candidates >= 0) o.rate_candidates = rate_candidates;
    if (exchange_pairs >= 0) o.exchange_pairs = exchange_pairs;
    if (rate_swaps >= 0) o.rate_swaps = rate_swaps;
    if (swap_min_gain >= 0.0) o.swap_min_gain = swap_min_gain;
  }
};

/// Sets the process exit code for a command that completes but reports failure (e.g. a check that found
/// mismatches: 1). Bad input is reported by throwing pdma::InputError (exit 2).
void set_exit_code(int code);

}  // namespace pdma::cli
