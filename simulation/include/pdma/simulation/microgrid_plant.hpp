// The microgrid model (pdma::microgrid::Model: eqs. 1-8 with the secondary control 22 and 24) as a simulation
// Plant: the scenario's events become parameter changes of the model between integration segments.
//
// Event semantics (docs/scenarios.md):
// - load "multiplier" f: every load at the node draws f times its case-file power at a given voltage (its RL
//   impedance, sized by the power flow at the operating point, divided by f; not cumulative);
// - load "p"/"q": the load's RL impedance becomes V0^2 / conj(P + jQ) (V0 the load's reference voltage in the case
//   file, 1 p.u. for impedance loads; X at f_base); an unset P or Q keeps the load's present value at V0; the load
//   must keep P >= 0 and Q > 0 (a series RL impedance);
// - communication graph: the adjacency A of (22)/(24); links of disconnected DGs are dropped;
// - pinning: Psi of (23); pins of disconnected DGs are dropped;
// - DG disconnection: the unit is tripped (microgrid::Model::set_dg_connected).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "pdma/microgrid/model.hpp"
#include "pdma/simulation/simulation.hpp"

namespace pdma::simulation {

/// The microgrid model as a Plant. Owns its microgrid::Model.
class MicrogridPlant final : public Plant {
 public:
  /// `model`: the case's model at its operating point (RL loads sized by the power flow). `load_v0`: each load's
  /// reference voltage V0 (p.u.) of the case file, the basis of "p"/"q" events (empty: 1 p.u. for every load).
  /// `record_nodes`: node ids (as in the case) whose voltage magnitude is recorded. Throws pdma::InputError on an
  /// unknown node id.
  explicit MicrogridPlant(microgrid::Model model, std::vector<double> load_v0 = {}, std::vector<int> record_nodes = {});

  int size() const override { return model_.size(); }
  std::vector<std::string> state_names() const override { return model_.state_names(); }
  void rhs(double t, ConstVectorMap x, VectorMap dx) override { model_.rhs(t, x, dx); }
  void jacobian(double t, ConstVectorMap x, MatrixMap J) override { model_.jacobian(t, x, J); }

  int n_dg() const override { return model_.case_data().n_dgs(); }
  std::vector<int> recorded_nodes() const override { return record_nodes_; }
  /// Throws pdma::InputError on a node without a load or an impossible P/Q (the scenario was validated, so this
  /// only happens for hand-made events).
  void apply_load_change(const Event& e) override;
  void set_communication(const pinning::Graph& g) override;
  void set_pinning(const std::vector<std::uint8_t>& pinned) override;
  void disconnect_dg(int dg) override;
  void outputs(double t, ConstVectorMap x, PlantOutputs& out) override;

  const microgrid::Model& model() const noexcept { return model_; }
  microgrid::Model& model() noexcept { return model_; }

 private:
  void push_graph();
  void push_pinning();

  microgrid::Model model_;
  std::vector<double> load_v0_;
  std::vector<int> record_nodes_;
  std::vector<int> record_bus_;
  std::vector<std::pair<int, int>> links_;  // the communication graph as given (all DGs)
  std::vector<std::uint8_t> pinned_;        // the pinning set as given
};

}  // namespace pdma::simulation
