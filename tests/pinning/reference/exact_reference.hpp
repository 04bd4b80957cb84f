// Test-only reference exact solver: the search of pinning/src/exact.cpp before the N = 20-40 speed work, kept
// verbatim (exact_reference.cpp) so the library's solver can be compared against it graph by graph.
#pragma once

#include "pdma/pinning/solver.hpp"

namespace pdma::pinning::reference {

class ReferenceExact {
 public:
  explicit ReferenceExact(const RateParams& params = {}, int max_agents = 64, const ExactBudget& budget = {})
      : params_(params), max_agents_(max_agents), budget_(budget) {}
  PinningResult solve(const Graph& g) const { return solve_impl(g, nullptr); }
  PinningResult solve(const Graph& g, const ExactHint& hint) const { return solve_impl(g, &hint); }

 private:
  PinningResult solve_impl(const Graph& g, const ExactHint* hint) const;
  RateParams params_;
  int max_agents_;
  ExactBudget budget_;
};

}  // namespace pdma::pinning::reference
