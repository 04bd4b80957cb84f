// Test fixture: the secondary-control layer of (22), (24) on an ideal droop network, whose error obeys (30) exactly.
//   states x = (omega_nl_1..m, V_nl_1..m); loads shared by droop: P_k = P_L (1/mp_k) / sum_j (1/mp_j), Q likewise
//   with nq; omega_k = omega_nl_k - mp_k P_k, V_k = V_nl_k - nq_k Q_k (eqs. 2-3);
//   omega_nl' = -Gc (L + C Psi)(omega - omega_ref) + Gc * sum_j a_kj (mp_j P_j - mp_k P_k)   (24), the last term 0
//   V_nl'     = -Gc (L + C Psi)(V - V_ref)                                                    (22)
// After a load step at t_e, with mp_k P_k = lambda for all k, omega(t) = omega_ref - dlambda exp(-Gc M (t - t_e)) 1,
// M = L + C Psi: the measured decay is Gc lambda_min(M) exactly. A disconnected DG carries no load and stops.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "pdma/simulation/simulation.hpp"

namespace pdma::simulation::testing {

class SecondaryPlant final : public Plant {
 public:
  SecondaryPlant(Eigen::VectorXd mp, Eigen::VectorXd nq, std::vector<int> load_nodes, Eigen::VectorXd p0,
                 Eigen::VectorXd q0, double gc = 30.0, double c = 1.0)
      : mp_(std::move(mp)), nq_(std::move(nq)), nodes_(std::move(load_nodes)), p0_(std::move(p0)), q0_(std::move(q0)),
        p_(p0_), q_(q0_), gc_(gc), c_(c), m_(static_cast<int>(mp_.size())), active_(m_, true), pinned_(m_, 0),
        adj_(Eigen::MatrixXd::Zero(m_, m_)) {
    rebuild();
  }
  int size() const override { return 2 * m_; }
  std::vector<std::string> state_names() const override {
    std::vector<std::string> n;
    for (const char* s : {"omega_nl", "V_nl"})
      for (int k = 1; k <= m_; ++k) n.push_back(std::string("DG").append(std::to_string(k)).append(".").append(s));
    return n;
  }
  int n_dg() const override { return m_; }
  std::vector<int> recorded_nodes() const override { return nodes_; }
  void apply_load_change(const Event& e) override {
    for (std::size_t i = 0; i < e.nodes.size(); ++i) {
      const auto it = std::find(nodes_.begin(), nodes_.end(), e.nodes[i]);
      if (it == nodes_.end()) throw std::invalid_argument("no load at node " + std::to_string(e.nodes[i]));
      const auto j = it - nodes_.begin();
      if (e.multiplier) {
        p_[j] = *e.multiplier * p0_[j];
        q_[j] = *e.multiplier * q0_[j];
      } else {
        if (!e.p.empty()) p_[j] = e.p[i];
        if (!e.q.empty()) q_[j] = e.q[i];
      }
    }
    rebuild();
  }
  void set_communication(const pinning::Graph& g) override {
    adj_ = g.adjacency();
    rebuild();
  }
  void set_pinning(const std::vector<std::uint8_t>& pinned) override {
    pinned_ = pinned;
    rebuild();
  }
  void disconnect_dg(int dg) override {
    active_[dg] = false;
    rebuild();
  }
  void outputs(double, ConstVectorMap x, PlantOutputs& o) override {
    o.omega = x.head(m_) - mp_.cwiseProduct(pk_);
    o.v = x.tail(m_) - nq_.cwiseProduct(qk_);
    o.p = pk_;
    o.q = qk_;
    o.omega_nl = x.head(m_);
    o.v_nl = x.tail(m_);
    o.node_v = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(nodes_.size()), o.v.mean());
  }
  void rhs(double, ConstVectorMap x, VectorMap dx) override {
    const Eigen::VectorXd eo = (x.head(m_) - mp_.cwiseProduct(pk_)).array() - omega_ref;
    const Eigen::VectorXd ev = (x.tail(m_) - nq_.cwiseProduct(qk_)).array() - v_ref;
    dx.head(m_) = -gc_ * (M_ * eo);
    dx.tail(m_) = -gc_ * (M_ * ev);
    const Eigen::VectorXd share = mp_.cwiseProduct(pk_);
    for (int k = 0; k < m_; ++k)
      if (active_[k])
        for (int j = 0; j < m_; ++j)
          if (active_[j] && adj_(k, j) != 0.0) dx[k] += gc_ * (share[j] - share[k]);
  }
  void jacobian(double, ConstVectorMap, MatrixMap J) override {
    J.topLeftCorner(m_, m_) = -gc_ * M_;
    J.bottomRightCorner(m_, m_) = -gc_ * M_;
  }
  /// x at the power-flow-like steady state: omega = omega_ref, V = V_ref.
  Eigen::VectorXd steady_state() const {
    Eigen::VectorXd x(2 * m_);
    x.head(m_) = mp_.cwiseProduct(pk_).array() + omega_ref;
    x.tail(m_) = nq_.cwiseProduct(qk_).array() + v_ref;
    return x;
  }
  const Eigen::MatrixXd& M() const { return M_; }
  double omega_ref = 1.0, v_ref = 1.0;

 private:
  void rebuild() {
    double sp = 0, sq = 0;
    for (int k = 0; k < m_; ++k)
      if (active_[k]) {
        sp += 1.0 / mp_[k];
        sq += 1.0 / nq_[k];
      }
    pk_ = Eigen::VectorXd::Zero(m_);
    qk_ = Eigen::VectorXd::Zero(m_);
    for (int k = 0; k < m_; ++k)
      if (active_[k]) {
        pk_[k] = p_.sum() / mp_[k] / sp;
        qk_[k] = q_.sum() / nq_[k] / sq;
      }
    M_ = Eigen::MatrixXd::Zero(m_, m_);
    for (int k = 0; k < m_; ++k) {
      if (!active_[k]) continue;
      for (int j = 0; j < m_; ++j)
        if (j != k && active_[j] && adj_(k, j) != 0.0) {
          M_(k, j) = -1.0;
          M_(k, k) += 1.0;
        }
      if (pinned_[k]) M_(k, k) += c_;
    }
  }
  Eigen::VectorXd mp_, nq_;
  std::vector<int> nodes_;
  Eigen::VectorXd p0_, q0_, p_, q_, pk_, qk_;
  double gc_, c_;
  int m_;
  std::vector<bool> active_;
  std::vector<std::uint8_t> pinned_;
  Eigen::MatrixXd adj_, M_;
};

}  // namespace pdma::simulation::testing
