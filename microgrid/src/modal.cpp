// Small-signal analysis: balancing, eigen-decomposition, participation factors, parameter sweeps.
#include "pdma/microgrid/modal.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace pdma::microgrid {

namespace {

/// QR iterations allowed per row (Eigen's default is 40; the stiff microgrid matrices sometimes need more).
constexpr Eigen::Index kMaxQrIterationsPerRow = 400;

/// Parlett-Reinsch balancing with powers of 2 (exact in floating point): returns d with D^-1 A D balanced.
Eigen::VectorXd balance(Eigen::MatrixXd& A) {
  const int n = static_cast<int>(A.rows());
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  bool done = false;
  for (int sweep = 0; sweep < 200 && !done; ++sweep) {
    done = true;
    for (int i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;
      for (int j = 0; j < n; ++j)
        if (j != i) {
          c += std::abs(A(j, i));
          r += std::abs(A(i, j));
        }
      if (c == 0.0 || r == 0.0) continue;
      double f = 1.0;
      const double s = c + r;
      double cc = c, rr = r;
      while (cc < rr / 2.0) {
        cc *= 2.0;
        rr /= 2.0;
        f *= 2.0;
      }
      while (cc >= rr * 2.0) {
        cc /= 2.0;
        rr *= 2.0;
        f /= 2.0;
      }
      if ((cc + rr) < 0.95 * s) {
        done = false;
        d(i) *= f;
        A.row(i) /= f;
        A.col(i) *= f;
      }
    }
  }
  return d;
}

void sort_order(const Eigen::VectorXcd& l, std::vector<int>& idx) {
  idx.resize(static_cast<std::size_t>(l.size()));
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) {
    if (l(a).real() != l(b).real()) return l(a).real() > l(b).real();
    return l(a).imag() < l(b).imag();
  });
}

}  // namespace

Eigen::VectorXcd balanced_eigenvalues(const Eigen::MatrixXd& A0) {
  Eigen::MatrixXd A = A0;
  balance(A);
  Eigen::EigenSolver<Eigen::MatrixXd> es;
  es.setMaxIterations(kMaxQrIterationsPerRow * A.rows()).compute(A, false);
  // Rarely the shifted QR stalls on the balanced matrix; the unbalanced one (same spectrum) then is the fallback.
  if (es.info() != Eigen::Success) es.compute(A0, false);
  if (es.info() != Eigen::Success) throw std::runtime_error("eigenvalues: the QR iterations did not converge");
  const Eigen::VectorXcd l = es.eigenvalues();
  std::vector<int> idx;
  sort_order(l, idx);
  Eigen::VectorXcd out(l.size());
  for (int i = 0; i < l.size(); ++i) out(i) = l(idx[static_cast<std::size_t>(i)]);
  return out;
}

ModalAnalysis::ModalAnalysis(const Model& model, Eigen::VectorXd x0) : model_(&model), x0_(std::move(x0)) {
  if (x0_.size() != model.size()) throw std::invalid_argument("ModalAnalysis: x0 has the wrong size");
}

void ModalAnalysis::compute() {
  const int n = model_->size();
  Eigen::MatrixXd J(n, n);
  model_->jacobian(0.0, x0_, J);
  removed_ = model_->frozen_states();
  keep_.clear();
  names_.clear();
  removed_names_.clear();
  for (int i : removed_) removed_names_.push_back(model_->state_names()[static_cast<std::size_t>(i)]);
  for (int i = 0, f = 0; i < n; ++i) {
    if (f < static_cast<int>(removed_.size()) && removed_[static_cast<std::size_t>(f)] == i) {
      ++f;
      continue;
    }
    keep_.push_back(i);
    names_.push_back(model_->state_names()[static_cast<std::size_t>(i)]);
  }
  const int r = static_cast<int>(keep_.size());
  A_.resize(r, r);
  for (int a = 0; a < r; ++a)
    for (int b = 0; b < r; ++b) A_(a, b) = J(keep_[static_cast<std::size_t>(a)], keep_[static_cast<std::size_t>(b)]);
  Eigen::MatrixXd B = A_;
  Eigen::VectorXd d = balance(B);
  Eigen::EigenSolver<Eigen::MatrixXd> es;
  es.setMaxIterations(kMaxQrIterationsPerRow * B.rows()).compute(B, true);
  if (es.info() != Eigen::Success) {
    // Rarely the shifted QR stalls on the balanced matrix; the unbalanced one (same spectrum) is the fallback.
    B = A_;
    d = Eigen::VectorXd::Ones(r);
    es.compute(B, true);
  }
  if (es.info() != Eigen::Success) throw std::runtime_error("ModalAnalysis: the QR iterations did not converge");
  const Eigen::VectorXcd l = es.eigenvalues();
  Eigen::MatrixXcd Vb = es.eigenvectors();
  std::vector<int> idx;
  sort_order(l, idx);
  lambda_.resize(r);
  V_.resize(r, r);
  for (int i = 0; i < r; ++i) {
    lambda_(i) = l(idx[static_cast<std::size_t>(i)]);
    Eigen::VectorXcd v = d.cast<std::complex<double>>().asDiagonal() * Vb.col(idx[static_cast<std::size_t>(i)]);  // undo balancing
    V_.col(i) = v / v.norm();
  }
  W_ = V_.partialPivLu().inverse();
  part_.resize(r, r);
  for (int i = 0; i < r; ++i) {
    double s = 0.0;
    for (int k = 0; k < r; ++k) {
      part_(k, i) = std::abs(V_(k, i) * W_(i, k));
      s += part_(k, i);
    }
    if (s > 0.0) part_.col(i) /= s;
  }
  computed_ = true;
}

Eigen::VectorXd ModalAnalysis::frequencies_hz() const {
  return lambda_.imag().cwiseAbs() / (2.0 * std::numbers::pi);
}

Eigen::VectorXd ModalAnalysis::damping_ratios() const {
  Eigen::VectorXd z(lambda_.size());
  for (int i = 0; i < lambda_.size(); ++i) {
    const double a = std::abs(lambda_(i));
    z(i) = a > 0.0 ? -lambda_(i).real() / a : 0.0;
  }
  return z;
}

std::vector<std::pair<std::string, double>> ModalAnalysis::dominant_states(int mode, int count) const {
  if (!computed_) throw std::logic_error("ModalAnalysis: call compute() first");
  if (mode < 0 || mode >= size()) throw std::invalid_argument("dominant_states: mode index out of range");
  std::vector<int> idx(static_cast<std::size_t>(size()));
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return part_(a, mode) > part_(b, mode); });
  std::vector<std::pair<std::string, double>> out;
  for (int i = 0; i < std::min(count, size()); ++i)
    out.emplace_back(names_[static_cast<std::size_t>(idx[static_cast<std::size_t>(i)])], part_(idx[static_cast<std::size_t>(i)], mode));
  return out;
}

double ModalAnalysis::max_real_part() const {
  if (!computed_) throw std::logic_error("ModalAnalysis: call compute() first");
  return lambda_.size() ? lambda_(0).real() : 0.0;
}

SweepParameter parse_sweep_parameter(const std::string& s) {
  if (s == "mp") return SweepParameter::mp;
  if (s == "nq") return SweepParameter::nq;
  if (s == "omega_c") return SweepParameter::omega_c;
  if (s == "load") return SweepParameter::load;
  if (s == "CP") return SweepParameter::CP;
  if (s == "C_omega") return SweepParameter::C_omega;
  if (s == "Cv") return SweepParameter::Cv;
  throw std::invalid_argument("sweep: expected one of mp, nq, omega_c, load, CP, C_omega, Cv; got \"" + s + "\"");
}

std::string to_string(SweepParameter p) {
  switch (p) {
    case SweepParameter::mp: return "mp";
    case SweepParameter::nq: return "nq";
    case SweepParameter::omega_c: return "omega_c";
    case SweepParameter::load: return "load";
    case SweepParameter::CP: return "CP";
    case SweepParameter::C_omega: return "C_omega";
    case SweepParameter::Cv: return "Cv";
  }
  return "?";
}

void SweepOptions::validate() const {
  if (!(from > 0.0) || !(to > 0.0)) throw std::invalid_argument("sweep: --from and --to must be positive factors");
  if (steps < 2) throw std::invalid_argument("sweep: --steps must be >= 2");
  if (steps > 1000) throw std::invalid_argument("sweep: --steps must be <= 1000");
}

Case scaled_case(const Case& c, SweepParameter p, double f) {
  Case s = c;
  for (Dg& d : s.dgs) {
    if (p == SweepParameter::mp) d.mp *= f;
    if (p == SweepParameter::nq) d.nq *= f;
    if (p == SweepParameter::omega_c) d.inverter.omega_c *= f;
  }
  if (p == SweepParameter::load)
    for (Load& l : s.loads) {
      if (l.model == LoadModel::Impedance) {
        l.r /= f;
        l.x /= f;
      } else {
        l.P0 *= f;
        l.Q0 *= f;
      }
    }
  if (p == SweepParameter::CP) s.secondary.CP *= f;
  if (p == SweepParameter::C_omega) s.secondary.C_omega *= f;
  if (p == SweepParameter::Cv) s.secondary.Cv *= f;
  return s;
}

std::vector<SweepPoint> sweep_modes(const Case& c, const SweepOptions& opt) {
  opt.validate();
  std::vector<SweepPoint> out;
  for (int i = 0; i < opt.steps; ++i) {
    SweepPoint pt;
    pt.factor = opt.from + (opt.to - opt.from) * i / (opt.steps - 1);
    const Case s = scaled_case(c, opt.parameter, pt.factor);
    OperatingPoint op = operating_point(s, opt.mode);
    if (!op.ok()) {
      pt.message = op.equilibrium.message;
      out.push_back(pt);
      continue;
    }
    ModalAnalysis ma(*op.model, op.equilibrium.x);
    try {
      ma.compute();
    } catch (const std::runtime_error& e) {
      pt.message = e.what();
      out.push_back(pt);
      continue;
    }
    pt.ok = true;
    pt.message = "ok";
    pt.eigenvalues = ma.eigenvalues();
    pt.max_real = ma.max_real_part();
    out.push_back(pt);
  }
  return out;
}

}  // namespace pdma::microgrid
