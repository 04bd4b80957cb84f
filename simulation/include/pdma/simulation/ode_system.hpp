// The interface between a physical model and the time-domain integrator: an explicit ODE x' = f(t, x; p) of fixed
// size with named states and an analytic dense Jacobian. Parameters p (loads, communication graph, pinning set) may
// change only between integration segments; the integrator is then re-initialised at the segment boundary.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace pdma::simulation {

/// Read-only view of a state vector (length size()); no copy.
using ConstVectorMap = Eigen::Map<const Eigen::VectorXd>;
/// Writable view of a derivative vector (length size()).
using VectorMap = Eigen::Map<Eigen::VectorXd>;
/// Writable view of a dense, column-major size() x size() Jacobian (SUNDIALS' dense storage).
using MatrixMap = Eigen::Map<Eigen::MatrixXd>;

/// An explicit ODE system x' = f(t, x). Implementations must be deterministic and must not allocate the maps.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  /// Number of states n >= 1; constant for the lifetime of the object.
  virtual int size() const = 0;
  /// Name of every state, in order (size() entries), e.g. "DG3.il_d"; used in solver error messages and files.
  virtual std::vector<std::string> state_names() const = 0;
  /// dx = f(t, x). Throwing is allowed; the integrator stops and rethrows with the time.
  virtual void rhs(double t, ConstVectorMap x, VectorMap dx) = 0;
  /// J = df/dx at (t, x). J arrives zeroed; write every non-zero entry.
  virtual void jacobian(double t, ConstVectorMap x, MatrixMap J) = 0;
};

}  // namespace pdma::simulation
