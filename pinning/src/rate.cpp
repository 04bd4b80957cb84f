#include "pdma/pinning/rate.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>

#include "pdma/pinning/detail/ldlt.hpp"
#include "pdma/pinning/detail/tolerance.hpp"

namespace pdma::pinning {

RateParams::RateParams(double control_gain_, double pinning_gain_, double rho_star_)
    : control_gain(control_gain_), pinning_gain(pinning_gain_), rho_star(rho_star_) {
  auto check = [](double v, const char* name) {
    if (!std::isfinite(v) || v <= 0.0)
      throw std::invalid_argument(std::string("RateParams: ") + name + " = " + std::to_string(v) +
                                  ": expected a finite value > 0");
  };
  check(control_gain, "control_gain (Gc)");
  check(pinning_gain, "pinning_gain (C)");
  check(rho_star, "rho_star (rho*)");
}

namespace {
void check_pins(int n, const PinSet& pins) {
  for (int p : pins)
    if (p < 0 || p >= n)
      throw std::invalid_argument("pinning set: agent id " + std::to_string(p + 1) + " out of range 1.." + std::to_string(n));
}
}  // namespace

double lambda_min(const Eigen::MatrixXd& laplacian, const PinSet& pins, double pinning_gain) {
  const auto n = static_cast<int>(laplacian.rows());
  if (laplacian.cols() != n || n < 1) throw std::invalid_argument("lambda_min: the Laplacian must be square and non-empty");
  check_pins(n, pins);
  Eigen::MatrixXd m = laplacian;
  for (int p : pins) m(p, p) += pinning_gain;
  if (n == 1) return m(0, 0);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m, Eigen::EigenvaluesOnly);
  return es.eigenvalues()(0);
}

double lambda_min(const Graph& g, const PinSet& pins, double pinning_gain) {
  return lambda_min(g.laplacian(), pins, pinning_gain);
}

double convergence_rate(const Graph& g, const PinSet& pins, const RateParams& params) {
  return params.control_gain * lambda_min(g, pins, params.pinning_gain);
}

struct RateEvaluator::Impl {
  explicit Impl(int n) : eig(n), chol(static_cast<std::size_t>(n) * n) {}
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig;
  std::vector<double> chol;  // N x N row-major factor workspace
};

RateEvaluator::RateEvaluator(int n_agents, const RateParams& params)
    : n_(n_agents), params_(params), laplacian_(Eigen::MatrixXd::Zero(n_agents, n_agents)), work_(n_agents, n_agents) {
  if (n_agents < 1 || n_agents > Graph::kMaxAgents)
    throw std::invalid_argument("RateEvaluator: n_agents = " + std::to_string(n_agents) + ": expected 1.." +
                                std::to_string(Graph::kMaxAgents));
  RateParams checked(params.control_gain, params.pinning_gain, params.rho_star);  // validates
  (void)checked;
  impl_ = std::make_unique<Impl>(n_agents);
}

RateEvaluator::RateEvaluator(const RateEvaluator& o)
    : n_(o.n_), params_(o.params_), laplacian_(o.laplacian_), work_(o.work_), impl_(std::make_unique<Impl>(o.n_)) {}

RateEvaluator& RateEvaluator::operator=(const RateEvaluator& o) {
  if (this != &o) *this = RateEvaluator(o);
  return *this;
}

RateEvaluator::RateEvaluator(RateEvaluator&&) noexcept = default;
RateEvaluator& RateEvaluator::operator=(RateEvaluator&&) noexcept = default;
RateEvaluator::~RateEvaluator() = default;

void RateEvaluator::set_laplacian(const Eigen::Ref<const Eigen::MatrixXd>& laplacian) {
  if (laplacian.rows() != n_ || laplacian.cols() != n_)
    throw std::invalid_argument("RateEvaluator: expected a " + std::to_string(n_) + " x " + std::to_string(n_) + " Laplacian");
  laplacian_ = laplacian;
}

void RateEvaluator::set_graph(const Graph& g) {
  if (g.n_agents() != n_)
    throw std::invalid_argument("RateEvaluator: graph has " + std::to_string(g.n_agents()) + " agents, expected " +
                                std::to_string(n_));
  g.laplacian(laplacian_);
}

bool RateEvaluator::feasible(const std::uint8_t* pinned) {
  const double shift = detail::feasibility_shift(params_);
  double* a = impl_->chol.data();
  for (int i = 0; i < n_; ++i)
    for (int j = 0; j <= i; ++j)
      a[static_cast<std::size_t>(i) * n_ + j] =
          laplacian_(i, j) + (i == j ? (pinned[i] ? params_.pinning_gain : 0.0) - shift : 0.0);
  return detail::ldl_positive_definite(a, n_);
}

double RateEvaluator::lambda_min(const std::uint8_t* pinned) {
  work_ = laplacian_;
  for (int i = 0; i < n_; ++i)
    if (pinned[i]) work_(i, i) += params_.pinning_gain;
  if (n_ == 1) return work_(0, 0);
  impl_->eig.compute(work_, Eigen::EigenvaluesOnly);
  return impl_->eig.eigenvalues()(0);
}

}  // namespace pdma::pinning

namespace pdma::pinning {

int cardinality_lower_bound(const Graph& g, const RateParams& params) {
  const int n = g.n_agents();
  const double mu = params.mu_star(), c = params.pinning_gain;
  const std::vector<int> label = g.component_labels();
  const int n_comp = n == 0 ? 0 : *std::max_element(label.begin(), label.end()) + 1;
  const Eigen::MatrixXd lap = g.laplacian();
  int total = 0;
  for (int comp = 0; comp < n_comp; ++comp) {
    std::vector<int> members;
    for (int i = 0; i < n; ++i)
      if (label[i] == comp) members.push_back(i);
    const int w = static_cast<int>(members.size());
    const int rayleigh = std::max(1, static_cast<int>(std::ceil(mu * w / c * (1.0 - 1e-9))));
    int weyl = 1;  // lambda_1(L_W) = 0 < mu*
    if (w > 1) {
      Eigen::MatrixXd block(w, w);
      for (int a = 0; a < w; ++a)
        for (int b = 0; b < w; ++b) block(a, b) = lap(members[a], members[b]);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(block, Eigen::EigenvaluesOnly);
      weyl = 0;
      for (int q = 0; q < w; ++q) weyl += es.eigenvalues()(q) < mu * (1.0 - 1e-9);
    }
    total += std::min(w, std::max(rayleigh, weyl));
  }
  return total;
}

}  // namespace pdma::pinning
