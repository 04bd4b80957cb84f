// Islanded power flow, eqs. (10)-(21): Newton's method on S_G - S_L - V conj(Y(omega) V) = 0 with an analytic
// Jacobian (polar form: dS/dtheta = j diag(V) conj(diag(I) - Y diag(V)), dS/d|V| = diag(V) conj(Y diag(V/|V|)) +
// conj(diag(I)) diag(V/|V|), dS/domega = diag(V) conj(dY/domega V)).
#include "pdma/microgrid/power_flow.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/LU>

namespace pdma::microgrid {

using cd = std::complex<double>;

std::string to_string(PowerFlowMode m) { return m == PowerFlowMode::Secondary ? "secondary" : "primary"; }

PowerFlowMode parse_power_flow_mode(const std::string& s) {
  if (s == "secondary") return PowerFlowMode::Secondary;
  if (s == "primary") return PowerFlowMode::Primary;
  throw std::invalid_argument("mode: expected \"secondary\" or \"primary\", got \"" + s + "\"");
}

void PowerFlowOptions::validate() const {
  if (!(tolerance > 0.0)) throw std::invalid_argument("PowerFlowOptions.tolerance: expected > 0");
  if (max_iterations < 1) throw std::invalid_argument("PowerFlowOptions.max_iterations: expected >= 1");
}

std::complex<double> PowerFlowResult::voltage(int bus) const { return std::polar(V(bus), theta(bus)); }

PowerFlowProblem::PowerFlowProblem(const Case& c, PowerFlowMode mode) : c_(&c), mode_(mode) {
  n_ = c.n_buses();
  m_ = c.n_dgs();
  ref_bus_ = c.dgs[static_cast<std::size_t>(c.reference_dg)].bus;
  dg_of_bus_.assign(static_cast<std::size_t>(n_), -1);
  for (int k = 0; k < m_; ++k) dg_of_bus_[static_cast<std::size_t>(c.dgs[static_cast<std::size_t>(k)].bus)] = k;
  theta_col_.assign(static_cast<std::size_t>(n_), -1);
  v_col_.assign(static_cast<std::size_t>(n_), -1);
  q_row_.assign(static_cast<std::size_t>(n_), -1);
  int col = 0;
  for (int i = 0; i < n_; ++i)
    if (i != ref_bus_) theta_col_[static_cast<std::size_t>(i)] = col++;
  int qrow = n_;
  for (int i = 0; i < n_; ++i) {
    const bool fixed_v = mode_ == PowerFlowMode::Secondary && dg_of_bus_[static_cast<std::size_t>(i)] >= 0;
    if (!fixed_v) {
      v_col_[static_cast<std::size_t>(i)] = col++;
      q_row_[static_cast<std::size_t>(i)] = qrow++;
    }
  }
  extra_col_ = col++;
  n_unknowns_ = col;
  if (qrow != n_unknowns_) throw std::logic_error("power flow: unknowns and equations differ");
}

Eigen::VectorXd PowerFlowProblem::flat_start() const {
  Eigen::VectorXd w = Eigen::VectorXd::Zero(n_unknowns_);
  double vstart = c_->secondary.V_ref, wstart = 0.0;
  if (mode_ == PowerFlowMode::Primary) {
    double vs = 0.0, ws = 0.0;
    for (const Dg& d : c_->dgs) {
      vs += d.V_nl;
      ws += d.omega_nl;
    }
    vstart = vs / m_;
    wstart = ws / m_;
  }
  for (int i = 0; i < n_; ++i)
    if (v_col_[static_cast<std::size_t>(i)] >= 0) w(v_col_[static_cast<std::size_t>(i)]) = vstart;
  w(extra_col_) = wstart;  // lambda = 0 (secondary) or omega = mean omega_nl (primary)
  return w;
}

PowerFlowProblem::State PowerFlowProblem::unpack(const Eigen::VectorXd& w) const {
  State s;
  s.V.resize(n_);
  s.th.resize(n_);
  for (int i = 0; i < n_; ++i) {
    const int tc = theta_col_[static_cast<std::size_t>(i)], vc = v_col_[static_cast<std::size_t>(i)];
    s.th(i) = tc >= 0 ? w(tc) : 0.0;
    s.V(i) = vc >= 0 ? w(vc) : c_->secondary.V_ref;
  }
  if (mode_ == PowerFlowMode::Secondary) {
    s.omega = c_->secondary.omega_ref;
    s.lambda = w(extra_col_);
  } else {
    s.omega = w(extra_col_);
  }
  return s;
}

Eigen::MatrixXcd PowerFlowProblem::admittance(double omega, bool derivative) const {
  // Y(omega) (or dY/domega): series branches y = 1/(r + j omega x), dy/domega = -j x y^2; shunts 1/rN and RL loads.
  Eigen::MatrixXcd Y = Eigen::MatrixXcd::Zero(n_, n_);
  auto branch = [&](double r, double x) {
    const cd y = 1.0 / cd(r, omega * x);
    return derivative ? cd(0.0, -x) * y * y : y;
  };
  for (const Line& l : c_->lines) {
    const cd y = branch(l.r, l.x);
    Y(l.from, l.from) += y;
    Y(l.to, l.to) += y;
    Y(l.from, l.to) -= y;
    Y(l.to, l.from) -= y;
  }
  for (const Load& l : c_->loads)
    if (l.model == LoadModel::Impedance) Y(l.bus, l.bus) += branch(l.r, l.x);
  if (!derivative)
    for (int i = 0; i < n_; ++i) Y(i, i) += 1.0 / c_->rN;
  return Y;
}

void PowerFlowProblem::mismatch(const Eigen::VectorXd& w, Eigen::VectorXd& F) const {
  const State s = unpack(w);
  const Eigen::MatrixXcd Y = admittance(s.omega, false);
  Eigen::VectorXcd V(n_);
  for (int i = 0; i < n_; ++i) V(i) = std::polar(s.V(i), s.th(i));
  const Eigen::VectorXcd I = Y * V;
  F.resize(n_unknowns_);
  for (int i = 0; i < n_; ++i) {
    cd S = -V(i) * std::conj(I(i));
    const int k = dg_of_bus_[static_cast<std::size_t>(i)];
    if (k >= 0) {
      const Dg& d = c_->dgs[static_cast<std::size_t>(k)];
      if (mode_ == PowerFlowMode::Secondary) {
        S += cd(s.lambda / d.mp, 0.0);  // Q_G is free at a voltage-controlled bus (no Q equation there)
      } else {
        S += cd((d.omega_nl - s.omega) / d.mp, (d.V_nl - s.V(i)) / d.nq);
      }
    }
    F(i) = S.real();
    if (q_row_[static_cast<std::size_t>(i)] >= 0) F(q_row_[static_cast<std::size_t>(i)]) = S.imag();
  }
  for (const Load& l : c_->loads) {
    if (l.model != LoadModel::Exponential) continue;
    const double u = s.V(l.bus) / l.V0;
    F(l.bus) -= l.P0 * std::pow(u, l.alpha);
    if (q_row_[static_cast<std::size_t>(l.bus)] >= 0) F(q_row_[static_cast<std::size_t>(l.bus)]) -= l.Q0 * std::pow(u, l.beta);
  }
}

void PowerFlowProblem::jacobian(const Eigen::VectorXd& w, Eigen::MatrixXd& J) const {
  const State s = unpack(w);
  const Eigen::MatrixXcd Y = admittance(s.omega, false);
  Eigen::VectorXcd V(n_), Vn(n_);
  for (int i = 0; i < n_; ++i) {
    V(i) = std::polar(s.V(i), s.th(i));
    Vn(i) = std::polar(1.0, s.th(i));
  }
  const Eigen::VectorXcd I = Y * V;
  J.setZero(n_unknowns_, n_unknowns_);
  // dS_inj/dtheta_j and dS_inj/dV_j, column by column; F = ... - S_inj.
  for (int j = 0; j < n_; ++j) {
    const int tc = theta_col_[static_cast<std::size_t>(j)], vc = v_col_[static_cast<std::size_t>(j)];
    if (tc < 0 && vc < 0) continue;
    for (int i = 0; i < n_; ++i) {
      const cd yij = Y(i, j);
      if (yij == cd(0.0) && i != j) continue;
      // dS_i/dtheta_j = j V_i conj(delta_ij I_i - Y_ij V_j)
      const cd dth = cd(0.0, 1.0) * V(i) * std::conj((i == j ? I(i) : cd(0.0)) - yij * V(j));
      // dS_i/dV_j = V_i conj(Y_ij Vn_j) + delta_ij conj(I_i) Vn_i
      const cd dv = V(i) * std::conj(yij * Vn(j)) + (i == j ? std::conj(I(i)) * Vn(i) : cd(0.0));
      const int qr = q_row_[static_cast<std::size_t>(i)];
      if (tc >= 0) {
        J(i, tc) -= dth.real();
        if (qr >= 0) J(qr, tc) -= dth.imag();
      }
      if (vc >= 0) {
        J(i, vc) -= dv.real();
        if (qr >= 0) J(qr, vc) -= dv.imag();
      }
    }
  }
  // The extra unknown.
  if (mode_ == PowerFlowMode::Primary) {
    const Eigen::MatrixXcd dY = admittance(s.omega, true);
    const Eigen::VectorXcd dI = dY * V;
    for (int i = 0; i < n_; ++i) {
      const cd dS = V(i) * std::conj(dI(i));
      J(i, extra_col_) -= dS.real();
      if (q_row_[static_cast<std::size_t>(i)] >= 0) J(q_row_[static_cast<std::size_t>(i)], extra_col_) -= dS.imag();
    }
  }
  for (int k = 0; k < m_; ++k) {
    const Dg& d = c_->dgs[static_cast<std::size_t>(k)];
    if (mode_ == PowerFlowMode::Secondary) {
      J(d.bus, extra_col_) += 1.0 / d.mp;
    } else {
      J(d.bus, extra_col_) -= 1.0 / d.mp;
      J(q_row_[static_cast<std::size_t>(d.bus)], v_col_[static_cast<std::size_t>(d.bus)]) -= 1.0 / d.nq;
    }
  }
  for (const Load& l : c_->loads) {
    if (l.model != LoadModel::Exponential) continue;
    const int vc = v_col_[static_cast<std::size_t>(l.bus)];
    if (vc < 0) continue;
    const double u = s.V(l.bus) / l.V0;
    J(l.bus, vc) -= l.P0 * l.alpha * std::pow(u, l.alpha - 1.0) / l.V0;
    J(q_row_[static_cast<std::size_t>(l.bus)], vc) -= l.Q0 * l.beta * std::pow(u, l.beta - 1.0) / l.V0;
  }
}

std::vector<std::string> PowerFlowProblem::unknown_names() const {
  std::vector<std::string> names(static_cast<std::size_t>(n_unknowns_));
  for (int i = 0; i < n_; ++i) {
    const std::string b = std::to_string(c_->buses[static_cast<std::size_t>(i)].id);
    if (theta_col_[static_cast<std::size_t>(i)] >= 0) names[static_cast<std::size_t>(theta_col_[static_cast<std::size_t>(i)])] = "theta[bus " + b + "]";
    if (v_col_[static_cast<std::size_t>(i)] >= 0) names[static_cast<std::size_t>(v_col_[static_cast<std::size_t>(i)])] = "V[bus " + b + "]";
  }
  names[static_cast<std::size_t>(extra_col_)] = mode_ == PowerFlowMode::Secondary ? "lambda" : "omega";
  return names;
}

void PowerFlowProblem::fill(const Eigen::VectorXd& w, PowerFlowResult& r) const {
  const State s = unpack(w);
  r.mode = mode_;
  r.omega = s.omega;
  r.V = s.V;
  r.theta = s.th;
  const Eigen::MatrixXcd Y = admittance(s.omega, false);
  Eigen::VectorXcd V(n_);
  for (int i = 0; i < n_; ++i) V(i) = std::polar(s.V(i), s.th(i));
  const Eigen::VectorXcd I = Y * V;
  const Eigen::VectorXcd Sinj = V.array() * I.conjugate().array();
  r.P_load = Eigen::VectorXd::Zero(n_);
  r.Q_load = Eigen::VectorXd::Zero(n_);
  for (const Load& l : c_->loads) {
    if (l.model == LoadModel::Impedance) {
      const cd S = s.V(l.bus) * s.V(l.bus) * std::conj(1.0 / cd(l.r, s.omega * l.x));
      r.P_load(l.bus) += S.real();
      r.Q_load(l.bus) += S.imag();
    } else {
      const double u = s.V(l.bus) / l.V0;
      r.P_load(l.bus) += l.P0 * std::pow(u, l.alpha);
      r.Q_load(l.bus) += l.Q0 * std::pow(u, l.beta);
    }
  }
  // Generation at each DG bus: secondary from lambda (P) and the bus balance (Q); primary from the droops (12).
  r.dg.clear();
  Eigen::VectorXd Pg = Eigen::VectorXd::Zero(n_), Qg = Eigen::VectorXd::Zero(n_);
  for (int k = 0; k < m_; ++k) {
    const Dg& d = c_->dgs[static_cast<std::size_t>(k)];
    DgFlow f;
    f.id = d.id;
    f.bus = d.bus;
    if (mode_ == PowerFlowMode::Secondary) {
      f.P_G = s.lambda / d.mp;
      // Q balance at the bus: Q_G = Q_load(V) + Q_injected (the exponential part is not in Y).
      double ql = 0.0;
      for (const Load& l : c_->loads)
        if (l.bus == d.bus && l.model == LoadModel::Exponential) ql += l.Q0 * std::pow(s.V(d.bus) / l.V0, l.beta);
      f.Q_G = Sinj(d.bus).imag() + ql;
      f.omega_nl = s.omega + d.mp * f.P_G;   // (12)
      f.V_nl = s.V(d.bus) + d.nq * f.Q_G;
    } else {
      f.omega_nl = d.omega_nl;
      f.V_nl = d.V_nl;
      f.P_G = (d.omega_nl - s.omega) / d.mp;
      f.Q_G = (d.V_nl - s.V(d.bus)) / d.nq;
    }
    Pg(d.bus) += f.P_G;
    Qg(d.bus) += f.Q_G;
    r.dg.push_back(f);
  }
  r.P = r.P_load - Pg;
  r.Q = r.Q_load - Qg;
  r.P_generation = Pg.sum();
  r.Q_generation = Qg.sum();
  r.P_demand = r.P_load.sum();
  r.Q_demand = r.Q_load.sum();
  // Series losses, eq. (21), summed per line; shunt dissipation V^2/rN.
  r.P_loss_lines = r.Q_loss_lines = 0.0;
  for (const Line& l : c_->lines) {
    const cd i = (V(l.from) - V(l.to)) / cd(l.r, s.omega * l.x);
    r.P_loss_lines += std::norm(i) * l.r;
    r.Q_loss_lines += std::norm(i) * s.omega * l.x;
  }
  r.P_loss_shunt = s.V.squaredNorm() / c_->rN;
}

namespace {
/// "; worst mismatches [p.u.]: P[bus 18] = 0.83, Q[bus 18] = -0.41, ..." for a failed solve: the `count` largest
/// |F| entries, named by the stacking of PowerFlowProblem::mismatch (P at every bus, then Q at the buses whose V is
/// an unknown, in the order of the V columns).
std::string worst_mismatches(const PowerFlowProblem& prob, const Case& c, const Eigen::VectorXd& F, int count) {
  std::vector<std::string> q_names;
  for (const std::string& u : prob.unknown_names())
    if (u.rfind("V[", 0) == 0) {
      std::string q = u;  // "V[bus 5]" -> "Q[bus 5]" (edited in place: GCC 12 warns on "Q" + string&&)
      q[0] = 'Q';
      q_names.push_back(std::move(q));
    }
  std::vector<int> order(static_cast<std::size_t>(F.size()));
  for (int i = 0; i < F.size(); ++i) order[static_cast<std::size_t>(i)] = i;
  const auto mag = [&](int i) { return std::isfinite(F(i)) ? std::abs(F(i)) : INFINITY; };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return mag(a) > mag(b); });
  std::string out = "; worst mismatches [p.u.]:";
  for (int k = 0; k < std::min<int>(count, static_cast<int>(order.size())); ++k) {
    const int i = order[static_cast<std::size_t>(k)];
    std::string name = i < c.n_buses() ? "P[bus " + std::to_string(c.buses[static_cast<std::size_t>(i)].id) + "]"
                       : static_cast<std::size_t>(i - c.n_buses()) < q_names.size()
                           ? q_names[static_cast<std::size_t>(i - c.n_buses())]
                           : "equation " + std::to_string(i);
    char buf[32];
    std::snprintf(buf, sizeof buf, " = %.6g", F(i));
    out += (k ? ", " : " ") + name + buf;
  }
  return out;
}
}  // namespace

PowerFlowResult solve_power_flow(const Case& c, const PowerFlowOptions& opt) {
  opt.validate();
  PowerFlowProblem prob(c, opt.mode);
  PowerFlowResult r;
  r.mode = opt.mode;
  r.tolerance = opt.tolerance;
  Eigen::VectorXd w = prob.flat_start(), F, Fnew, wnew;
  Eigen::MatrixXd J;
  prob.mismatch(w, F);
  double res = F.lpNorm<Eigen::Infinity>();
  int it = 0;
  r.message = "converged";
  while (res > opt.tolerance) {
    if (it >= opt.max_iterations) {
      r.message = "not converged: iteration cap " + std::to_string(opt.max_iterations) + " reached (residual " +
                  std::to_string(res) + ")" + worst_mismatches(prob, c, F, 3);
      break;
    }
    prob.jacobian(w, J);
    Eigen::PartialPivLU<Eigen::MatrixXd> lu(J);
    const Eigen::VectorXd dw = lu.solve(-F);
    // A numerically singular Newton matrix (reciprocal condition estimate at rounding level) gives a meaningless
    // step even when it is finite: refused with the estimate.
    const double rcond = lu.rcond();
    if (!dw.allFinite() || !(rcond > 1e-15)) {
      char buf[96];
      std::snprintf(buf, sizeof buf, " (reciprocal condition estimate %.3g)", rcond);
      r.message = "not converged: singular or ill-conditioned Jacobian at iteration " + std::to_string(it + 1) + buf +
                  worst_mismatches(prob, c, F, 3);
      break;
    }
    // Step halving while the mismatch grows (at most 8 halvings); Newton's full step near the solution.
    double step = 1.0, resnew = 0.0;
    for (int h = 0; h < 9; ++h, step *= 0.5) {
      wnew = w + step * dw;
      prob.mismatch(wnew, Fnew);
      resnew = Fnew.allFinite() ? Fnew.lpNorm<Eigen::Infinity>() : INFINITY;
      if (resnew < res) break;
    }
    ++it;
    if (!std::isfinite(resnew)) {
      r.message = "not converged: the iterate diverged at iteration " + std::to_string(it) +
                  worst_mismatches(prob, c, F, 3);
      break;
    }
    w = wnew;
    F = Fnew;
    res = resnew;
  }
  r.iterations = it;
  r.residual = res;
  r.converged = res <= opt.tolerance;
  prob.fill(w, r);
  if (r.converged && (r.V.minCoeff() <= 0.0)) {
    r.converged = false;
    r.message = "not converged: the solution has a non-positive voltage magnitude";
  }
  return r;
}

Case with_impedance_loads(const Case& c, const PowerFlowResult& pf) {
  Case out = c;
  for (std::size_t i = 0; i < out.loads.size(); ++i) {
    Load& l = out.loads[i];
    if (l.model != LoadModel::Exponential) continue;
    const double V = pf.V(l.bus);
    const cd S(pf.P_load(l.bus), pf.Q_load(l.bus));
    const cd Z = V * V / std::conj(S);
    l.model = LoadModel::Impedance;
    l.r = Z.real();
    l.x = Z.imag() / pf.omega;
  }
  return out;
}

}  // namespace pdma::microgrid
