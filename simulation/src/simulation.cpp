// The segment loop of a time-domain run.
#include "pdma/simulation/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <stdexcept>

namespace pdma::simulation {

IntegratorSettings integrator_settings(const SolverSpec& s) {
  IntegratorSettings out;
  out.rtol = s.rtol;
  out.atol = s.atol;
  out.max_step = s.max_step;
  return out;
}

SimulationResult run_simulation(Plant& plant, const Eigen::VectorXd& x0, const Scenario& sc,
                                const pinning::Graph& comm0, PolicyEngine& engine, RunWriter& writer,
                                const IntegratorSettings& settings, double until, const RunControl& control) {
  if (!(control.flush_interval > 0.0))
    throw std::invalid_argument("simulation: RunControl.flush_interval must be > 0");
  const auto wall0 = std::chrono::steady_clock::now();
  auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };
  const int m = plant.n_dg();
  if (comm0.n_agents() != m)
    throw std::invalid_argument("simulation: the communication graph has " + std::to_string(comm0.n_agents()) +
                                " agents, the plant " + std::to_string(m) + " DGs");
  if (x0.size() != plant.size())
    throw std::invalid_argument("simulation: initial state of size " + std::to_string(x0.size()) + ", expected " +
                                std::to_string(plant.size()));
  const double t_final = until > 0.0 ? std::min(until, sc.duration) : sc.duration;
  const double eps = 1e-9 * std::max(1.0, t_final);

  SimulationResult res;
  Integrator integ(plant, settings);
  const std::vector<std::string> names = plant.state_names();
  pinning::Graph comm = comm0;
  std::vector<bool> active(static_cast<std::size_t>(m), true);
  std::vector<std::uint8_t> pinned(static_cast<std::size_t>(m), 0);
  RateInForce in_force;
  pinning::PinSet set_in_force;
  struct Pending { double time; pinning::PinSet set; };
  std::deque<Pending> pending;  // decisions not yet in force, in effective-time order

  auto apply_set = [&](const pinning::PinSet& set) {
    set_in_force = set;
    std::fill(pinned.begin(), pinned.end(), 0);
    for (int i : set) pinned[i] = 1;
    plant.set_pinning(pinned);
    in_force = engine.evaluate(comm, set_in_force, active);
  };
  auto decide = [&](double t, bool initial) {
    const Decision& d = engine.decide(t, comm, active, initial);
    writer.record_decision(d);
    if (d.effective_time <= t + eps)
      apply_set(d.set);
    else
      pending.push_back({d.effective_time, d.set});
  };

  plant.set_communication(comm);
  writer.record_graph(0.0, comm, active);
  decide(0.0, true);

  PlantOutputs out;
  RunSample sample;
  auto record = [&](double t, const Eigen::VectorXd& x) {
    plant.outputs(t, ConstVectorMap(x.data(), x.size()), out);
    sample.time = t;
    sample.omega = out.omega;
    sample.v = out.v;
    sample.p = out.p;
    sample.q = out.q;
    sample.omega_nl = out.omega_nl;
    sample.v_nl = out.v_nl;
    sample.node_v = out.node_v;
    sample.pinned = pinned;
    sample.rate = in_force.rate;
    sample.lambda_min = in_force.lambda_min;
    writer.append(sample);
    ++res.samples;
  };

  // Applies every scenario event at time t (within eps) and every pinning change due by t.
  std::size_t next_event = 0;
  auto apply_boundary = [&](double t) {
    bool comm_changed = false;
    while (next_event < sc.events.size() && sc.events[next_event].time <= t + eps) {
      const Event& e = sc.events[next_event++];
      switch (e.kind) {
        case EventKind::load_change: plant.apply_load_change(e); break;
        case EventKind::link_failure:
          for (const auto& l : e.links) comm.remove_edge(l.u, l.v);
          comm_changed = true;
          break;
        case EventKind::link_restoration:
          for (const auto& l : e.links) comm.add_edge(l.u, l.v);
          comm_changed = true;
          break;
        case EventKind::dg_disconnection:
          plant.disconnect_dg(e.dg);
          active[e.dg] = false;
          comm_changed = true;
          break;
      }
    }
    if (comm_changed) {
      plant.set_communication(comm);
      writer.record_graph(t, comm, active);
      in_force = engine.evaluate(comm, set_in_force, active);  // the old set on the new graph, until re-pinned
      decide(t, false);
    }
    while (!pending.empty() && pending.front().time <= t + eps) {
      apply_set(pending.front().set);
      pending.pop_front();
    }
  };

  double t = 0.0;
  Eigen::VectorXd x = x0;
  const double step = sc.output_step;
  long k_out = 0;  // next output index: time k_out * step
  auto out_time = [&](long k) { return std::min(static_cast<double>(k) * step, t_final); };
  auto stop_requested = [&] { return control.stop && control.stop->load(std::memory_order_relaxed); };
  double last_flush = 0.0;
  auto flush = [&] {
    writer.set_state(t, x, names);
    writer.flush();
    last_flush = t;
  };
  record(0.0, x);
  k_out = 1;
  try {
    apply_boundary(0.0);
    flush();
    while (t < t_final - eps && !res.interrupted) {
      double boundary = t_final;
      if (next_event < sc.events.size()) boundary = std::min(boundary, sc.events[next_event].time);
      if (!pending.empty()) boundary = std::min(boundary, pending.front().time);
      if (boundary <= t + eps) {  // coincident boundaries: apply and go on
        apply_boundary(t);
        continue;
      }
      integ.reinit(t, x, boundary);
      ++res.segments;
      while (true) {
        const double to = out_time(k_out);
        if (to <= boundary + eps) {
          const double target = std::abs(to - boundary) <= eps ? boundary : to;
          x = integ.advance(target);
          t = target;
          record(t, x);
          ++k_out;
          if (target == boundary || target >= t_final) break;
          if (stop_requested()) {
            res.interrupted = true;
            break;
          }
          if (t - last_flush >= control.flush_interval) flush();
        } else {
          x = integ.advance(boundary);
          t = boundary;
          break;
        }
      }
      if (res.interrupted) break;
      apply_boundary(t);
      flush();
      if (t < t_final - eps && stop_requested()) res.interrupted = true;
    }
  } catch (const std::exception& e) {
    res.stats = integ.stats();
    try {
      // Keep the last good state: a SolverError leaves the integrator at its last successful step.
      writer.set_state(integ.t() > t ? integ.t() : t, integ.t() > t ? integ.x() : x, names);
      writer.abort(e.what(), res.stats, wall());
    } catch (...) {  // the original error matters more than a failing write
    }
    throw;
  }
  res.stats = integ.stats();
  res.t_end = t;
  res.wall_time_s = wall();
  res.decisions = engine.decisions();
  if (res.interrupted) {
    writer.set_state(t, x, names);
    writer.interrupt("interrupted at t = " + std::to_string(t) + " s", res.stats, res.wall_time_s);
  } else {
    writer.finish(res.stats, res.wall_time_s);
  }
  return res;
}

}  // namespace pdma::simulation
