// The microgrid ODE (eqs. 1-8, 22, 24): one templated evaluation serves rhs() (double) and jacobian() (forward-mode
// automatic differentiation, Eigen's AutoDiffScalar with 16 derivative lanes, columns grouped by a colouring of
// the Jacobian's sparsity pattern so that a few passes give the whole matrix).
#include "pdma/microgrid/model.hpp"

#include "pdma/microgrid/frame.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <stdexcept>

#include <Eigen/LU>
#include <unsupported/Eigen/AutoDiff>

namespace pdma::microgrid {

namespace {
constexpr int kLanes = 16;
using Deriv = Eigen::Matrix<double, kLanes, 1>;
using Ad = Eigen::AutoDiffScalar<Deriv>;
/// Regularisation of |v| = sqrt(v_d^2 + v_q^2 + eps^2) [p.u.]: smooth at v = 0; changes |v| = 1 by 5e-13.
constexpr double kEps2 = 1e-12;
/// Nominal frequency in the controllers' feed-forward terms (p.u.).
constexpr double kOmegaN = 1.0;
const char* const kDgStateNames[kDgStates] = {"delta", "P",    "Q",    "phi_d", "phi_q", "gamma_d", "gamma_q",
                                              "il_d",  "il_q", "vo_d", "vo_q",  "io_d",  "io_q"};
}  // namespace

std::string to_string(ControlMode m) { return m == ControlMode::Primary ? "primary" : "secondary"; }

ControlMode parse_control_mode(const std::string& s) {
  if (s == "primary") return ControlMode::Primary;
  if (s == "secondary") return ControlMode::Secondary;
  throw std::invalid_argument("mode: expected \"secondary\" or \"primary\", got \"" + s + "\"");
}

PowerFlowMode power_flow_mode(ControlMode m) {
  return m == ControlMode::Primary ? PowerFlowMode::Primary : PowerFlowMode::Secondary;
}

struct Model::AdWork {
  std::vector<Ad> x, dx, vb;
  std::vector<int> colour;                 ///< per column
  int n_colours = 0;
  std::vector<std::vector<int>> rows;      ///< per column: rows of its structural non-zeros
  bool pattern_ok = false;
};

Model::Model(Case c, ControlMode mode) : c_(std::move(c)), mode_(mode), ad_(std::make_unique<AdWork>()) {
  for (std::size_t i = 0; i < c_.loads.size(); ++i)
    if (c_.loads[i].model != LoadModel::Impedance)
      throw std::invalid_argument("Model: load " + std::to_string(i) +
                                  " is not an impedance load; convert the case with with_impedance_loads()");
  m_ = c_.n_dgs();
  nb_ = c_.n_buses();
  line0_ = kDgStates * m_;
  load0_ = line0_ + 2 * static_cast<int>(c_.lines.size());
  sec0_ = load0_ + 2 * static_cast<int>(c_.loads.size());
  n_ = sec0_ + 2 * m_;
  for (const Load& l : c_.loads) {
    load_r0_.push_back(l.r);
    load_x0_.push_back(l.x);
  }
  dg_at_bus_.assign(static_cast<std::size_t>(nb_), {});
  for (int k = 0; k < m_; ++k) dg_at_bus_[static_cast<std::size_t>(c_.dgs[static_cast<std::size_t>(k)].bus)].push_back(k);
  adj_ = Eigen::MatrixXd::Zero(m_, m_);
  psi_ = Eigen::VectorXd::Zero(m_);
  connected_.assign(static_cast<std::size_t>(m_), 1);
  set_communication(c_.secondary.links);
  set_pinned(c_.secondary.pinned);
  vb_.assign(static_cast<std::size_t>(2 * nb_ + 3 * m_), 0.0);
  build_names();
}

Model::~Model() = default;
Model::Model(const Model& o)
    : c_(o.c_), mode_(o.mode_), n_(o.n_), m_(o.m_), nb_(o.nb_), line0_(o.line0_), load0_(o.load0_), sec0_(o.sec0_),
      names_(o.names_), load_r0_(o.load_r0_), load_x0_(o.load_x0_), adj_(o.adj_), psi_(o.psi_),
      connected_(o.connected_), dg_at_bus_(o.dg_at_bus_), vb_(o.vb_), ad_(std::make_unique<AdWork>()) {}
Model& Model::operator=(const Model& o) {
  if (this != &o) {
    Model tmp(o);
    *this = std::move(tmp);
  }
  return *this;
}
Model::Model(Model&&) noexcept = default;
Model& Model::operator=(Model&&) noexcept = default;

void Model::build_names() {
  names_.assign(static_cast<std::size_t>(n_), "");
  for (int k = 0; k < m_; ++k) {
    const std::string dg = "DG" + std::to_string(c_.dgs[static_cast<std::size_t>(k)].id) + ".";
    for (int s = 0; s < kDgStates; ++s) names_[static_cast<std::size_t>(kDgStates * k + s)] = dg + kDgStateNames[s];
    names_[static_cast<std::size_t>(omega_nl_state(k))] = dg + "omega_nl";
    names_[static_cast<std::size_t>(V_nl_state(k))] = dg + "V_nl";
  }
  for (std::size_t l = 0; l < c_.lines.size(); ++l) {
    const std::string s = "line" + std::to_string(l + 1) + "(" +
                          std::to_string(c_.buses[static_cast<std::size_t>(c_.lines[l].from)].id) + "-" +
                          std::to_string(c_.buses[static_cast<std::size_t>(c_.lines[l].to)].id) + ").";
    names_[static_cast<std::size_t>(line_state(static_cast<int>(l), 0))] = s + "i_D";
    names_[static_cast<std::size_t>(line_state(static_cast<int>(l), 1))] = s + "i_Q";
  }
  for (std::size_t l = 0; l < c_.loads.size(); ++l) {
    const std::string s = "load" + std::to_string(l + 1) + "(bus " +
                          std::to_string(c_.buses[static_cast<std::size_t>(c_.loads[l].bus)].id) + ").";
    names_[static_cast<std::size_t>(load_state(static_cast<int>(l), 0))] = s + "i_D";
    names_[static_cast<std::size_t>(load_state(static_cast<int>(l), 1))] = s + "i_Q";
  }
}

void Model::set_load_impedance(int l, double r, double x) {
  if (l < 0 || l >= static_cast<int>(c_.loads.size())) throw std::invalid_argument("set_load_impedance: load index out of range");
  if (!(r >= 0.0) || !(x > 0.0)) throw std::invalid_argument("set_load_impedance: expected R >= 0 and X > 0");
  c_.loads[static_cast<std::size_t>(l)].r = r;
  c_.loads[static_cast<std::size_t>(l)].x = x;
}

void Model::scale_load(int l, double factor) {
  if (!(factor > 0.0)) throw std::invalid_argument("scale_load: expected a positive factor");
  if (l < 0 || l >= static_cast<int>(c_.loads.size())) throw std::invalid_argument("scale_load: load index out of range");
  // S = V^2 / conj(Z): scaling the power by f at the same voltage divides the impedance by f.
  set_load_impedance(l, load_r0_[static_cast<std::size_t>(l)] / factor, load_x0_[static_cast<std::size_t>(l)] / factor);
}

void Model::set_communication(const std::vector<std::pair<int, int>>& links) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(m_, m_);
  for (const auto& [u, v] : links) {
    if (u < 0 || v < 0 || u >= m_ || v >= m_ || u == v)
      throw std::invalid_argument("set_communication: bad link {" + std::to_string(u) + ", " + std::to_string(v) + "}");
    a(u, v) = a(v, u) = 1.0;
  }
  adj_ = a;
  if (ad_) ad_->pattern_ok = false;
}

void Model::set_pinned(const std::vector<int>& pinned) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(m_);
  for (int k : pinned) {
    if (k < 0 || k >= m_) throw std::invalid_argument("set_pinned: DG index " + std::to_string(k) + " out of range");
    p(k) = 1.0;
  }
  psi_ = p;
  if (ad_) ad_->pattern_ok = false;
}

void Model::set_dg_connected(int k, bool connected) {
  if (k < 0 || k >= m_) throw std::invalid_argument("set_dg_connected: DG index " + std::to_string(k) + " out of range");
  connected_[static_cast<std::size_t>(k)] = connected ? 1 : 0;
  if (ad_) ad_->pattern_ok = false;
}

std::vector<int> Model::frozen_states() const {
  std::vector<int> f{dg_state(c_.reference_dg, DgState::delta)};
  if (mode_ == ControlMode::Primary)
    for (int k = 0; k < m_; ++k) {
      f.push_back(omega_nl_state(k));
      f.push_back(V_nl_state(k));
    }
  std::sort(f.begin(), f.end());
  return f;
}

template <class T>
void Model::eval(const T* x, T* dx, T* work) const {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const double wb = c_.base.omega();
  T* vb = work;                  // 2 per bus: node voltage D, Q (eq. 8)
  T* wk = work + 2 * nb_;        // per DG: omega_k
  T* vm = wk + m_;               // per DG: |vb_k|
  T* mpP = vm + m_;              // per DG: mp_k P_k
  for (int i = 0; i < 2 * nb_; ++i) vb[i] = T(0.0);
  for (int k = 0; k < m_; ++k) {
    if (!connected_[static_cast<std::size_t>(k)]) continue;  // tripped: no current into the network
    const T* s = x + kDgStates * k;
    const int b = c_.dgs[static_cast<std::size_t>(k)].bus;
    const T cd = cos(s[0]), sd = sin(s[0]);
    const Pair<T> io = to_common(cd, sd, s[11], s[12]);  // io_DQ = T(delta) io_dq
    vb[2 * b] += io.d;
    vb[2 * b + 1] += io.q;
  }
  for (std::size_t l = 0; l < c_.lines.size(); ++l) {
    const Line& ln = c_.lines[l];
    const T& iD = x[line0_ + 2 * static_cast<int>(l)];
    const T& iQ = x[line0_ + 2 * static_cast<int>(l) + 1];
    vb[2 * ln.from] -= iD;
    vb[2 * ln.from + 1] -= iQ;
    vb[2 * ln.to] += iD;
    vb[2 * ln.to + 1] += iQ;
  }
  for (std::size_t l = 0; l < c_.loads.size(); ++l) {
    const int b = c_.loads[l].bus;
    vb[2 * b] -= x[load0_ + 2 * static_cast<int>(l)];
    vb[2 * b + 1] -= x[load0_ + 2 * static_cast<int>(l) + 1];
  }
  for (int i = 0; i < 2 * nb_; ++i) vb[i] *= c_.rN;

  const int ref = c_.reference_dg;
  const T wcom = x[sec0_ + 2 * ref] - c_.dgs[static_cast<std::size_t>(ref)].mp * x[kDgStates * ref + 1];

  for (int k = 0; k < m_; ++k) {
    const Dg& dg = c_.dgs[static_cast<std::size_t>(k)];
    const InverterParams& p = dg.inverter;
    const T* s = x + kDgStates * k;
    T* f = dx + kDgStates * k;
    const T &P = s[1], &Q = s[2], &phid = s[3], &phiq = s[4], &gd = s[5], &gq = s[6], &ild = s[7], &ilq = s[8],
            &vod = s[9], &voq = s[10], &iod = s[11], &ioq = s[12];
    const T& wnl = x[sec0_ + 2 * k];
    const T& Vnl = x[sec0_ + 2 * k + 1];
    const T cd = cos(s[0]), sd = sin(s[0]);
    const T& vbD = vb[2 * dg.bus];
    const T& vbQ = vb[2 * dg.bus + 1];
    const Pair<T> vbl = to_local(cd, sd, vbD, vbQ);        // vb_dq = T(delta)^T vb_DQ
    const T& vbd = vbl.d;
    const T& vbq = vbl.q;
    const T w = wnl - dg.mp * P;                           // eq. (3)
    const bool pogaku = p.model == InverterModel::Pogaku;
    // Eq. (1): Pogaku measures at the filter capacitor (vo), the bus-regulated variant at the bus (vb).
    const Pair<T> pq = pogaku ? power(Pair<T>{vod, voq}, Pair<T>{iod, ioq}) : power(vbl, Pair<T>{iod, ioq});
    const T& pt = pq.d;
    const T& qt = pq.q;
    f[1] = p.omega_c * (pt - P);                           // eq. (2)
    f[2] = p.omega_c * (qt - Q);
    f[0] = k == ref ? T(0.0) : T(wb * (w - wcom));
    // Voltage reference, eq. (3): V* = V_nl - nq Q. Pogaku: vo_d* = V*. Bus-regulated: the coupling drop added,
    // vo_d* = V* + |vb + (rc + j omega xc) io| - |vb|, so that |vb| = V* in steady state.
    const T Vs = Vnl - dg.nq * Q;
    const T vmag = sqrt(vbd * vbd + vbq * vbq + kEps2);
    T vodref = Vs;
    if (!pogaku) {
      const T ed = vbd + p.rc * iod - w * p.xc * ioq;
      const T eq = vbq + p.rc * ioq + w * p.xc * iod;
      vodref = Vs + sqrt(ed * ed + eq * eq + kEps2) - vmag;
    }
    const T evd = vodref - vod, evq = -voq;
    f[3] = evd;
    f[4] = evq;
    const T ildref = p.F * iod - kOmegaN * p.bf * voq + p.Kpv * evd + p.Kiv * phid;
    const T ilqref = p.F * ioq + kOmegaN * p.bf * vod + p.Kpv * evq + p.Kiv * phiq;
    const T eid = ildref - ild, eiq = ilqref - ilq;
    f[5] = eid;
    f[6] = eiq;
    const T vid = -kOmegaN * p.xf * ilq + p.Kpc * eid + p.Kic * gd;
    const T viq = kOmegaN * p.xf * ild + p.Kpc * eiq + p.Kic * gq;
    // LCL filter, eq. (5), in p.u. with time in seconds: L di/dt = (x/omega_b) di/dt.
    f[7] = (wb / p.xf) * (-p.rf * ild + vid - vod) + wb * w * ilq;
    f[8] = (wb / p.xf) * (-p.rf * ilq + viq - voq) - wb * w * ild;
    f[9] = (wb / p.bf) * (ild - iod) + wb * w * voq;
    f[10] = (wb / p.bf) * (ilq - ioq) - wb * w * vod;
    f[11] = (wb / p.xc) * (-p.rc * iod + vod - vbd) + wb * w * ioq;
    f[12] = (wb / p.xc) * (-p.rc * ioq + voq - vbq) - wb * w * iod;
    wk[k] = w;
    vm[k] = vmag;
    mpP[k] = dg.mp * P;
    if (!connected_[static_cast<std::size_t>(k)])
      for (int i = 0; i < kDgStates; ++i) f[i] = T(0.0);  // tripped unit: every state held
  }
  // Lines, eq. (6), and RL loads, eq. (7), in the common frame rotating at omega_com.
  for (std::size_t l = 0; l < c_.lines.size(); ++l) {
    const Line& ln = c_.lines[l];
    const int i = line0_ + 2 * static_cast<int>(l);
    dx[i] = (wb / ln.x) * (-ln.r * x[i] + vb[2 * ln.from] - vb[2 * ln.to]) + wb * wcom * x[i + 1];
    dx[i + 1] = (wb / ln.x) * (-ln.r * x[i + 1] + vb[2 * ln.from + 1] - vb[2 * ln.to + 1]) - wb * wcom * x[i];
  }
  for (std::size_t l = 0; l < c_.loads.size(); ++l) {
    const Load& ld = c_.loads[l];
    const int i = load0_ + 2 * static_cast<int>(l);
    dx[i] = (wb / ld.x) * (-ld.r * x[i] + vb[2 * ld.bus]) + wb * wcom * x[i + 1];
    dx[i + 1] = (wb / ld.x) * (-ld.r * x[i + 1] + vb[2 * ld.bus + 1]) - wb * wcom * x[i];
  }
  // Secondary control, eqs. (22) and (24) differentiated: d(omega_nl)/dt = mp P' + C_omega(...) + CP(...).
  const Secondary& sc = c_.secondary;
  for (int k = 0; k < m_; ++k) {
    T& fw = dx[sec0_ + 2 * k];
    T& fv = dx[sec0_ + 2 * k + 1];
    if (mode_ == ControlMode::Primary || !connected_[static_cast<std::size_t>(k)]) {
      fw = T(0.0);
      fv = T(0.0);
      continue;
    }
    const Dg& dg = c_.dgs[static_cast<std::size_t>(k)];
    T cw = psi_(k) * sc.Cg_omega * (sc.omega_ref - wk[k]);
    T cv = psi_(k) * sc.Cgv * (sc.V_ref - vm[k]);
    T cp = T(0.0);
    for (int j = 0; j < m_; ++j) {
      if (adj_(k, j) == 0.0) continue;
      cw += wk[j] - wk[k];
      cv += vm[j] - vm[k];
      cp += mpP[j] - mpP[k];
    }
    fw = dg.mp * dx[kDgStates * k + 1] + sc.C_omega * cw + sc.CP * cp;
    fv = dg.nq * dx[kDgStates * k + 2] + sc.Cv * cv;
  }
}

void Model::rhs(double /*t*/, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> dx) const {
  if (x.size() != n_ || dx.size() != n_) throw std::invalid_argument("Model::rhs: vector size differs from size()");
  eval<double>(x.data(), dx.data(), vb_.data());
}

void Model::jacobian(double /*t*/, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::MatrixXd> J) const {
  if (x.size() != n_ || J.rows() != n_ || J.cols() != n_)
    throw std::invalid_argument("Model::jacobian: sizes differ from size()");
  AdWork& w = *ad_;
  if (w.x.size() != static_cast<std::size_t>(n_)) {
    w.x.assign(static_cast<std::size_t>(n_), Ad(0.0, Deriv::Zero()));
    w.dx.assign(static_cast<std::size_t>(n_), Ad(0.0, Deriv::Zero()));
    w.vb.assign(vb_.size(), Ad(0.0, Deriv::Zero()));
    w.pattern_ok = false;
  }
  if (!w.pattern_ok) {
    // Structural pattern: dense AD passes at two generic states, in secondary mode (a superset of primary), then a
    // greedy colouring of the columns (columns sharing no row share a colour, hence one derivative lane).
    const ControlMode saved = mode_;
    const_cast<Model*>(this)->mode_ = ControlMode::Secondary;
    std::vector<std::vector<char>> nz(static_cast<std::size_t>(n_), std::vector<char>(static_cast<std::size_t>(n_), 0));
    for (int g = 0; g < 2; ++g) {
      for (int i = 0; i < n_; ++i) {
        const double frac = std::fmod((i + 1 + 7 * g) * 0.6180339887498949, 1.0);
        w.x[static_cast<std::size_t>(i)] = Ad(0.2 + 0.6 * frac, Deriv::Zero());
      }
      for (int c0 = 0; c0 < n_; c0 += kLanes) {
        const int nc = std::min(kLanes, n_ - c0);
        for (int j = 0; j < nc; ++j) w.x[static_cast<std::size_t>(c0 + j)].derivatives()(j) = 1.0;
        eval<Ad>(w.x.data(), w.dx.data(), w.vb.data());
        for (int r = 0; r < n_; ++r)
          for (int j = 0; j < nc; ++j)
            if (w.dx[static_cast<std::size_t>(r)].derivatives()(j) != 0.0) nz[static_cast<std::size_t>(c0 + j)][static_cast<std::size_t>(r)] = 1;
        for (int j = 0; j < nc; ++j) w.x[static_cast<std::size_t>(c0 + j)].derivatives().setZero();
      }
    }
    const_cast<Model*>(this)->mode_ = saved;
    w.rows.assign(static_cast<std::size_t>(n_), {});
    for (int c = 0; c < n_; ++c)
      for (int r = 0; r < n_; ++r)
        if (nz[static_cast<std::size_t>(c)][static_cast<std::size_t>(r)]) w.rows[static_cast<std::size_t>(c)].push_back(r);
    w.colour.assign(static_cast<std::size_t>(n_), -1);
    std::vector<std::vector<char>> used_rows;  // per colour: rows already covered
    for (int c = 0; c < n_; ++c) {
      int col = 0;
      for (; col < static_cast<int>(used_rows.size()); ++col) {
        bool clash = false;
        for (int r : w.rows[static_cast<std::size_t>(c)])
          if (used_rows[static_cast<std::size_t>(col)][static_cast<std::size_t>(r)]) {
            clash = true;
            break;
          }
        if (!clash) break;
      }
      if (col == static_cast<int>(used_rows.size())) used_rows.emplace_back(static_cast<std::size_t>(n_), 0);
      for (int r : w.rows[static_cast<std::size_t>(c)]) used_rows[static_cast<std::size_t>(col)][static_cast<std::size_t>(r)] = 1;
      w.colour[static_cast<std::size_t>(c)] = col;
    }
    w.n_colours = static_cast<int>(used_rows.size());
    w.pattern_ok = true;
  }
  J.setZero();
  for (int i = 0; i < n_; ++i) w.x[static_cast<std::size_t>(i)] = Ad(x(i), Deriv::Zero());
  for (int c0 = 0; c0 < w.n_colours; c0 += kLanes) {
    for (int i = 0; i < n_; ++i) {
      const int lane = w.colour[static_cast<std::size_t>(i)] - c0;
      Deriv& d = w.x[static_cast<std::size_t>(i)].derivatives();
      d.setZero();
      if (lane >= 0 && lane < kLanes) d(lane) = 1.0;
    }
    eval<Ad>(w.x.data(), w.dx.data(), w.vb.data());
    for (int i = 0; i < n_; ++i) {
      const int lane = w.colour[static_cast<std::size_t>(i)] - c0;
      if (lane < 0 || lane >= kLanes) continue;
      for (int r : w.rows[static_cast<std::size_t>(i)]) J(r, i) = w.dx[static_cast<std::size_t>(r)].derivatives()(lane);
    }
  }
}

Eigen::MatrixXd Model::bus_voltages(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  Eigen::VectorXd dx(n_);
  eval<double>(x.data(), dx.data(), vb_.data());
  Eigen::MatrixXd v(nb_, 2);
  for (int b = 0; b < nb_; ++b) {
    v(b, 0) = vb_[static_cast<std::size_t>(2 * b)];
    v(b, 1) = vb_[static_cast<std::size_t>(2 * b + 1)];
  }
  return v;
}

DgOutputs Model::outputs(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  const Eigen::MatrixXd v = bus_voltages(x);
  DgOutputs o;
  o.omega.resize(m_);
  o.V.resize(m_);
  o.P.resize(m_);
  o.Q.resize(m_);
  o.omega_nl.resize(m_);
  o.V_nl.resize(m_);
  for (int k = 0; k < m_; ++k) {
    const Dg& d = c_.dgs[static_cast<std::size_t>(k)];
    o.P(k) = x(dg_state(k, DgState::P));
    o.Q(k) = x(dg_state(k, DgState::Q));
    o.omega_nl(k) = x(omega_nl_state(k));
    o.V_nl(k) = x(V_nl_state(k));
    o.omega(k) = o.omega_nl(k) - d.mp * o.P(k);
    o.V(k) = std::hypot(v(d.bus, 0), v(d.bus, 1));
  }
  return o;
}

Eigen::VectorXd Model::zero_state() const {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n_);
  for (int k = 0; k < m_; ++k) {
    x(omega_nl_state(k)) = c_.dgs[static_cast<std::size_t>(k)].omega_nl;
    x(V_nl_state(k)) = c_.dgs[static_cast<std::size_t>(k)].V_nl;
  }
  return x;
}

Eigen::VectorXd Model::state_from_power_flow(const PowerFlowResult& pf) const {
  using cd = std::complex<double>;
  const cd j(0.0, 1.0);
  if (pf.V.size() != nb_) throw std::invalid_argument("state_from_power_flow: the result is for another case");
  const double w = pf.omega;
  std::vector<cd> V(static_cast<std::size_t>(nb_)), inj(static_cast<std::size_t>(nb_));
  for (int b = 0; b < nb_; ++b) {
    V[static_cast<std::size_t>(b)] = pf.voltage(b);
    inj[static_cast<std::size_t>(b)] = V[static_cast<std::size_t>(b)] / c_.rN;  // current into rN
  }
  std::vector<cd> il(c_.lines.size()), ild(c_.loads.size());
  for (std::size_t l = 0; l < c_.lines.size(); ++l) {
    const Line& ln = c_.lines[l];
    il[l] = (V[static_cast<std::size_t>(ln.from)] - V[static_cast<std::size_t>(ln.to)]) / cd(ln.r, w * ln.x);
    inj[static_cast<std::size_t>(ln.from)] += il[l];
    inj[static_cast<std::size_t>(ln.to)] -= il[l];
  }
  for (std::size_t l = 0; l < c_.loads.size(); ++l) {
    const Load& ld = c_.loads[l];
    ild[l] = V[static_cast<std::size_t>(ld.bus)] / cd(ld.r, w * ld.x);
    inj[static_cast<std::size_t>(ld.bus)] += ild[l];
  }
  // DG output currents from KCL at their buses (eq. 8 holds exactly), inverter terminal vo = vb + Zc io.
  std::vector<cd> io(static_cast<std::size_t>(m_)), vo(static_cast<std::size_t>(m_));
  for (int k = 0; k < m_; ++k) {
    const Dg& d = c_.dgs[static_cast<std::size_t>(k)];
    io[static_cast<std::size_t>(k)] = inj[static_cast<std::size_t>(d.bus)] / static_cast<double>(dg_at_bus_[static_cast<std::size_t>(d.bus)].size());
    vo[static_cast<std::size_t>(k)] = V[static_cast<std::size_t>(d.bus)] + cd(d.inverter.rc, w * d.inverter.xc) * io[static_cast<std::size_t>(k)];
  }
  const double phi_ref = std::arg(vo[static_cast<std::size_t>(c_.reference_dg)]);
  const cd rot = std::polar(1.0, -phi_ref);  // power-flow frame -> common frame
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n_);
  for (std::size_t l = 0; l < c_.lines.size(); ++l) {
    const cd i = il[l] * rot;
    x(line_state(static_cast<int>(l), 0)) = i.real();
    x(line_state(static_cast<int>(l), 1)) = i.imag();
  }
  for (std::size_t l = 0; l < c_.loads.size(); ++l) {
    const cd i = ild[l] * rot;
    x(load_state(static_cast<int>(l), 0)) = i.real();
    x(load_state(static_cast<int>(l), 1)) = i.imag();
  }
  for (int k = 0; k < m_; ++k) {
    const Dg& d = c_.dgs[static_cast<std::size_t>(k)];
    const InverterParams& p = d.inverter;
    const double phik = std::arg(vo[static_cast<std::size_t>(k)]);
    const cd to_dq = std::polar(1.0, -phik);  // power-flow frame -> inverter frame (vo on the d axis)
    const cd vbk = V[static_cast<std::size_t>(d.bus)] * to_dq, iok = io[static_cast<std::size_t>(k)] * to_dq;
    const cd vok = vo[static_cast<std::size_t>(k)] * to_dq;
    const cd ilk = iok + j * w * p.bf * vok;             // capacitor current in steady state
    const cd vik = vok + cd(p.rf, w * p.xf) * ilk;       // inverter voltage
    // The measured power of eq. (1) in steady state: at the capacitor (Pogaku) or at the bus (bus-regulated).
    const cd S = (p.model == InverterModel::Pogaku ? vok : vbk) * std::conj(iok);
    double delta = phik - phi_ref;
    delta = std::remainder(delta, 2.0 * std::numbers::pi);
    x(dg_state(k, DgState::delta)) = k == c_.reference_dg ? 0.0 : delta;
    x(dg_state(k, DgState::P)) = S.real();
    x(dg_state(k, DgState::Q)) = S.imag();
    x(dg_state(k, DgState::il_d)) = ilk.real();
    x(dg_state(k, DgState::il_q)) = ilk.imag();
    x(dg_state(k, DgState::vo_d)) = vok.real();
    x(dg_state(k, DgState::vo_q)) = 0.0;
    x(dg_state(k, DgState::io_d)) = iok.real();
    x(dg_state(k, DgState::io_q)) = iok.imag();
    // Controllers at rest: errors zero, so the integrators hold the outputs.
    x(dg_state(k, DgState::gamma_d)) = (vik.real() + kOmegaN * p.xf * ilk.imag()) / p.Kic;
    x(dg_state(k, DgState::gamma_q)) = (vik.imag() - kOmegaN * p.xf * ilk.real()) / p.Kic;
    x(dg_state(k, DgState::phi_d)) = (ilk.real() - p.F * iok.real() + kOmegaN * p.bf * vok.imag()) / p.Kiv;
    x(dg_state(k, DgState::phi_q)) = (ilk.imag() - p.F * iok.imag() - kOmegaN * p.bf * vok.real()) / p.Kiv;
    if (mode_ == ControlMode::Primary) {
      x(omega_nl_state(k)) = d.omega_nl;
      x(V_nl_state(k)) = d.V_nl;
    } else {
      x(omega_nl_state(k)) = w + d.mp * S.real();
      // Steady state of eq. (3): the regulated magnitude (|vo| for Pogaku, |vb| bus-regulated) = V_nl - nq Q.
      const double Vreg = p.model == InverterModel::Pogaku ? std::abs(vok) : std::abs(V[static_cast<std::size_t>(d.bus)]);
      x(V_nl_state(k)) = Vreg + d.nq * S.imag();
    }
  }
  return x;
}

void EquilibriumOptions::validate() const {
  if (!(tolerance > 0.0)) throw std::invalid_argument("EquilibriumOptions.tolerance: expected > 0");
  if (max_iterations < 0) throw std::invalid_argument("EquilibriumOptions.max_iterations: expected >= 0");
  if (!(continuation_step > 0.0)) throw std::invalid_argument("EquilibriumOptions.continuation_step: expected > 0 s");
  if (continuation_steps < 0) throw std::invalid_argument("EquilibriumOptions.continuation_steps: expected >= 0");
  if (continuation_check < 1) throw std::invalid_argument("EquilibriumOptions.continuation_check: expected >= 1");
}

double scaled_residual(const Model& model, const Eigen::VectorXd& x) {
  const int n = model.size();
  Eigen::VectorXd f(n);
  Eigen::MatrixXd J(n, n);
  model.rhs(0.0, x, f);
  model.jacobian(0.0, x, J);
  double r = 0.0;
  for (int i = 0; i < n; ++i) {
    const double scale = std::max(1.0, (J.row(i).cwiseAbs() * x.cwiseAbs().asDiagonal()).sum());
    r = std::max(r, std::abs(f(i)) / scale);
  }
  return r;
}

namespace {

/// Damped Newton on the non-frozen states `freei`, from `guess`.
Equilibrium newton(const Model& model, const Eigen::VectorXd& guess, const std::vector<int>& freei,
                   const EquilibriumOptions& opt) {
  const int n = model.size();
  if (guess.size() != n) throw std::invalid_argument("find_equilibrium: guess has the wrong size");
  const int nf = static_cast<int>(freei.size());
  Equilibrium e;
  e.x = guess;
  e.residual_initial = e.residual = scaled_residual(model, e.x);
  Eigen::VectorXd f(n), ff(nf);
  Eigen::MatrixXd J(n, n), Jf(nf, nf);
  while (e.residual > opt.tolerance && e.iterations < opt.max_iterations) {
    model.rhs(0.0, e.x, f);
    model.jacobian(0.0, e.x, J);
    for (int a = 0; a < nf; ++a) {
      ff(a) = f(freei[static_cast<std::size_t>(a)]);
      for (int b = 0; b < nf; ++b) Jf(a, b) = J(freei[static_cast<std::size_t>(a)], freei[static_cast<std::size_t>(b)]);
    }
    // Rows, then columns, scaled to unit largest entry before the LU (diagonal equilibration): the entries span
    // ~1e9 (rN / L of short lines) down to ~1e-3 (secondary-control rows).
    Eigen::VectorXd rs(nf), cs(nf);
    for (int a = 0; a < nf; ++a) {
      const double m = Jf.row(a).cwiseAbs().maxCoeff();
      rs(a) = m > 0.0 ? 1.0 / m : 1.0;
    }
    Jf = rs.asDiagonal() * Jf;
    for (int b = 0; b < nf; ++b) {
      const double m = Jf.col(b).cwiseAbs().maxCoeff();
      cs(b) = m > 0.0 ? 1.0 / m : 1.0;
    }
    Jf = Jf * cs.asDiagonal();
    const Eigen::VectorXd d = cs.asDiagonal() * Eigen::PartialPivLU<Eigen::MatrixXd>(Jf).solve(-(rs.asDiagonal() * ff));
    if (!d.allFinite()) {
      e.message = "singular Jacobian";
      break;
    }
    // Damped Newton: halve the step while the scaled residual does not decrease (at most 30 halvings).
    double step = 1.0, best = e.residual;
    Eigen::VectorXd trial = e.x;
    for (int h = 0; h < 31; ++h, step *= 0.5) {
      trial = e.x;
      for (int a = 0; a < nf; ++a) trial(freei[static_cast<std::size_t>(a)]) += step * d(a);
      const double r = scaled_residual(model, trial);
      if (std::isfinite(r) && r < best) {
        best = r;
        break;
      }
    }
    ++e.iterations;
    if (!(best < e.residual)) {
      e.message = "no descent along the Newton direction";
      break;
    }
    e.x = trial;
    e.residual = best;
  }
  e.converged = e.residual <= opt.tolerance;
  if (e.message.empty())
    e.message = e.converged ? "converged" : "not converged after " + std::to_string(e.iterations) + " Newton steps";
  return e;
}

}  // namespace

Equilibrium find_equilibrium(const Model& model, const Eigen::VectorXd& guess, const EquilibriumOptions& opt) {
  opt.validate();
  const int n = model.size();
  if (guess.size() != n) throw std::invalid_argument("find_equilibrium: guess has the wrong size");
  const std::vector<int> frozen = model.frozen_states();
  std::vector<int> freei;
  for (int i = 0, f = 0; i < n; ++i) {
    if (f < static_cast<int>(frozen.size()) && frozen[static_cast<std::size_t>(f)] == i) {
      ++f;
      continue;
    }
    freei.push_back(i);
  }
  Equilibrium e = newton(model, guess, freei, opt);
  if (e.converged || opt.continuation_steps == 0) return e;
  // Pseudo-transient continuation from the guess: linearly implicit Euler, x += (I / tau - J)^-1 f(x).
  const int nf = static_cast<int>(freei.size());
  const double initial = e.residual_initial;
  const std::string newton_message = e.message;
  Eigen::VectorXd x = guess, f(n), ff(nf);
  Eigen::MatrixXd J(n, n), M(nf, nf);
  for (int step = 1; step <= opt.continuation_steps; ++step) {
    model.rhs(0.0, x, f);
    model.jacobian(0.0, x, J);
    for (int a = 0; a < nf; ++a) {
      ff(a) = f(freei[static_cast<std::size_t>(a)]);
      for (int b = 0; b < nf; ++b) M(a, b) = -J(freei[static_cast<std::size_t>(a)], freei[static_cast<std::size_t>(b)]);
      M(a, a) += 1.0 / opt.continuation_step;
    }
    const Eigen::VectorXd d = Eigen::PartialPivLU<Eigen::MatrixXd>(M).solve(ff);
    if (!d.allFinite()) break;
    for (int a = 0; a < nf; ++a) x(freei[static_cast<std::size_t>(a)]) += d(a);
    if (step % opt.continuation_check != 0 && step != opt.continuation_steps) continue;
    Equilibrium t = newton(model, x, freei, opt);
    if (t.converged) {
      t.residual_initial = initial;
      t.continuation_steps = step;
      t.message = "converged after " + std::to_string(step) + " pseudo-transient steps of " +
                  std::to_string(opt.continuation_step) + " s (Newton from the guess: " + newton_message + ")";
      return t;
    }
  }
  e.message += "; pseudo-transient continuation did not reach a steady state either";
  return e;
}

Equilibrium equilibrium_from_power_flow(const Model& model, const PowerFlowOptions& pf, const EquilibriumOptions& eq) {
  PowerFlowOptions o = pf;
  o.mode = power_flow_mode(model.mode());
  const PowerFlowResult r = solve_power_flow(model.case_data(), o);
  if (!r.converged) {
    Equilibrium e;
    e.x = model.zero_state();
    e.message = "power flow: " + r.message;
    return e;
  }
  return find_equilibrium(model, model.state_from_power_flow(r), eq);
}

OperatingPoint operating_point(const Case& c, ControlMode mode, const PowerFlowOptions& pf, const EquilibriumOptions& eq) {
  OperatingPoint op;
  PowerFlowOptions o = pf;
  o.mode = power_flow_mode(mode);
  op.power_flow = solve_power_flow(c, o);
  if (!op.power_flow.converged) {
    op.equilibrium.message = "power flow: " + op.power_flow.message;
    return op;
  }
  op.model = std::make_unique<Model>(with_impedance_loads(c, op.power_flow), mode);
  op.equilibrium = find_equilibrium(*op.model, op.model->state_from_power_flow(op.power_flow), eq);
  return op;
}

}  // namespace pdma::microgrid
