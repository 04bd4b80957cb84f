// MicrogridPlant: scenario events as parameter changes of pdma::microgrid::Model.
#include "pdma/simulation/microgrid_plant.hpp"

#include <cmath>
#include <string>

#include "pdma/core/error.hpp"

namespace pdma::simulation {

MicrogridPlant::MicrogridPlant(microgrid::Model model, std::vector<double> load_v0, std::vector<int> record_nodes)
    : model_(std::move(model)), load_v0_(std::move(load_v0)), record_nodes_(std::move(record_nodes)) {
  const microgrid::Case& c = model_.case_data();
  if (load_v0_.empty()) load_v0_.assign(c.loads.size(), 1.0);
  if (load_v0_.size() != c.loads.size())
    throw std::invalid_argument("MicrogridPlant: load_v0 needs one value per load (" + std::to_string(c.loads.size()) +
                                ")");
  for (int id : record_nodes_) {
    const int b = c.bus_index(id);
    if (b < 0) throw InputError(c.source + ": node " + std::to_string(id) + " (recorded voltage) is not in the case");
    record_bus_.push_back(b);
  }
  links_ = c.secondary.links;
  pinned_.assign(static_cast<std::size_t>(c.n_dgs()), 0);
  for (int k : c.secondary.pinned) pinned_[static_cast<std::size_t>(k)] = 1;
}

void MicrogridPlant::apply_load_change(const Event& e) {
  const microgrid::Case& c = model_.case_data();
  for (std::size_t i = 0; i < e.nodes.size(); ++i) {
    const int node = e.nodes[i];
    const int b = c.bus_index(node);
    bool found = false;
    for (std::size_t l = 0; l < c.loads.size(); ++l) {
      if (c.loads[l].bus != b) continue;
      found = true;
      const int li = static_cast<int>(l);
      if (e.multiplier) {
        model_.scale_load(li, *e.multiplier);
        continue;
      }
      // New P and/or Q at the reference voltage V0: Z = V0^2 / conj(S), X at f_base (omega = 1 p.u.).
      const double v0 = load_v0_[l];
      const double r = c.loads[l].r, x = c.loads[l].x, z2 = r * r + x * x;
      double p = v0 * v0 * r / z2, q = v0 * v0 * x / z2;  // the present S at V0
      if (!e.p.empty()) p = e.p[i];
      if (!e.q.empty()) q = e.q[i];
      if (!(p >= 0.0) || !(q > 0.0))
        throw InputError("load change at t = " + std::to_string(e.time) + " s, node " + std::to_string(node) +
                         ": a series RL load needs P >= 0 and Q > 0, got P = " + std::to_string(p) +
                         ", Q = " + std::to_string(q));
      const double s2 = p * p + q * q;
      model_.set_load_impedance(li, v0 * v0 * p / s2, v0 * v0 * q / s2);
    }
    if (!found)
      throw InputError("load change at t = " + std::to_string(e.time) + " s: node " + std::to_string(node) +
                       " has no load in case " + c.name);
  }
}

void MicrogridPlant::push_graph() {
  std::vector<std::pair<int, int>> live;
  for (const auto& [u, v] : links_)
    if (model_.dg_connected(u) && model_.dg_connected(v)) live.emplace_back(u, v);
  model_.set_communication(live);
}

void MicrogridPlant::push_pinning() {
  std::vector<int> set;
  for (std::size_t k = 0; k < pinned_.size(); ++k)
    if (pinned_[k] && model_.dg_connected(static_cast<int>(k))) set.push_back(static_cast<int>(k));
  model_.set_pinned(set);
}

void MicrogridPlant::set_communication(const pinning::Graph& g) {
  if (g.n_agents() != n_dg())
    throw std::invalid_argument("MicrogridPlant: graph of " + std::to_string(g.n_agents()) + " agents for " +
                                std::to_string(n_dg()) + " DGs");
  links_.clear();
  for (const pinning::Edge& e : g.edges()) links_.emplace_back(e.u, e.v);
  push_graph();
}

void MicrogridPlant::set_pinning(const std::vector<std::uint8_t>& pinned) {
  if (static_cast<int>(pinned.size()) != n_dg())
    throw std::invalid_argument("MicrogridPlant: pinning needs one flag per DG");
  pinned_ = pinned;
  push_pinning();
}

void MicrogridPlant::disconnect_dg(int dg) {
  model_.set_dg_connected(dg, false);
  push_graph();
  push_pinning();
}

void MicrogridPlant::outputs(double /*t*/, ConstVectorMap x, PlantOutputs& out) {
  const microgrid::DgOutputs o = model_.outputs(x);
  out.omega = o.omega;
  out.v = o.V;
  out.p = o.P;
  out.q = o.Q;
  out.omega_nl = o.omega_nl;
  out.v_nl = o.V_nl;
  out.node_v.resize(static_cast<Eigen::Index>(record_bus_.size()));
  if (!record_bus_.empty()) {
    const Eigen::MatrixXd vb = model_.bus_voltages(x);
    for (std::size_t i = 0; i < record_bus_.size(); ++i)
      out.node_v(static_cast<Eigen::Index>(i)) = std::hypot(vb(record_bus_[i], 0), vb(record_bus_[i], 1));
  }
}

}  // namespace pdma::simulation
