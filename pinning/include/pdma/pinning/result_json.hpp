// The JSON form of a pinning answer: what `pdma decide --json` prints and pdma.solve returns.
#pragma once

#include <string_view>

#include <nlohmann/json.hpp>

#include "pdma/pinning/solver.hpp"

namespace pdma::pinning {

/// {"pinning" (1-based ids), "cardinality", "lambda_min", "rate", "feasible", "optimal", "solver", "elapsed_us"};
/// for solver "exact" also the proven bounds "cardinality_lower_bound", "lambda_upper_bound" and "stopped".
nlohmann::json result_json(const PinningResult& r, std::string_view solver);

}  // namespace pdma::pinning
