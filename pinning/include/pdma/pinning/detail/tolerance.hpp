// Internal: the tolerance of the feasibility test (33) and of the tie rule of (34), shared by every solver, the rate
// evaluator and the decoder; not part of the public API.
#pragma once

#include "pdma/pinning/rate.hpp"

namespace pdma::pinning::detail {

/// Relative tolerance of the feasibility test and of the tie rule: rate(S) >= rho* (1 - kRelTol) is feasible.
inline constexpr double kRelTol = 1e-12;

/// The shift of the feasibility test: mu* (1 - kRelTol), so that S is feasible iff L + C Psi_S - shift I is
/// positive definite.
inline double feasibility_shift(const RateParams& p) noexcept { return p.mu_star() * (1.0 - kRelTol); }

}  // namespace pdma::pinning::detail
