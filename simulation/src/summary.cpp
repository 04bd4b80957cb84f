// Run summary metrics.
#include "pdma/simulation/summary.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "pdma/core/json_reader.hpp"
#include "pdma/simulation/scenario.hpp"

namespace pdma::simulation {

void SummarySettings::validate() const {
  auto bad = [](const char* f, double v, const char* e) {
    throw std::invalid_argument(std::string("summary settings: field '") + f + "' = " + std::to_string(v) +
                                ": expected " + e);
  };
  if (!(omega_band > 0.0)) bad("omega_band", omega_band, "> 0");
  if (!(v_band > 0.0)) bad("v_band", v_band, "> 0");
  if (!(fit_upper > 0.0 && fit_upper <= 1.0)) bad("fit_upper", fit_upper, "in (0, 1]");
  if (!(fit_lower > 0.0 && fit_lower < fit_upper)) bad("fit_lower", fit_lower, "in (0, fit_upper)");
  if (!(fit_floor >= 0.0)) bad("fit_floor", fit_floor, ">= 0");
  if (fit_min_points < 2) bad("fit_min_points", fit_min_points, ">= 2");
}

DecayFit fit_exponential_decay(const Eigen::VectorXd& t, const Eigen::VectorXd& err, double t0, double t1, double floor,
                               int min_points) {
  DecayFit f;
  f.t_begin = t0;
  f.t_end = t1;
  // Least squares of y = log(err) on x = t, centred for accuracy.
  double sx = 0, sy = 0;
  int n = 0;
  for (Eigen::Index i = 0; i < t.size(); ++i)
    if (t[i] >= t0 && t[i] <= t1 && err[i] > floor && std::isfinite(err[i])) {
      sx += t[i];
      sy += std::log(err[i]);
      ++n;
    }
  f.points = n;
  if (n < std::max(2, min_points)) return f;
  const double mx = sx / n, my = sy / n;
  double sxx = 0, sxy = 0, syy = 0;
  for (Eigen::Index i = 0; i < t.size(); ++i)
    if (t[i] >= t0 && t[i] <= t1 && err[i] > floor && std::isfinite(err[i])) {
      const double dx = t[i] - mx, dy = std::log(err[i]) - my;
      sxx += dx * dx;
      sxy += dx * dy;
      syy += dy * dy;
    }
  if (!(sxx > 0.0)) return f;
  const double slope = sxy / sxx;
  f.rate = -slope;
  f.r2 = syy > 0.0 ? (sxy * sxy) / (sxx * syy) : 1.0;
  f.ok = true;
  return f;
}

DecayFit fit_tail_decay(const Eigen::VectorXd& t, const Eigen::VectorXd& err, double t0, double t1,
                        const SummarySettings& s) {
  Eigen::Index ipk = -1;
  for (Eigen::Index i = 0; i < t.size(); ++i)
    if (t[i] >= t0 && t[i] <= t1 && (ipk < 0 || err[i] > err[ipk])) ipk = i;
  DecayFit none;
  none.t_begin = t0;
  none.t_end = t1;
  if (ipk < 0 || !(err[ipk] > s.fit_floor)) return none;
  const double peak = err[ipk];
  Eigen::Index a = ipk;
  while (a < t.size() && t[a] <= t1 && err[a] > s.fit_upper * peak) ++a;
  if (a >= t.size() || t[a] > t1) return none;
  Eigen::Index b = a;
  const double stop = std::max(s.fit_lower * peak, s.fit_floor);
  while (b + 1 < t.size() && t[b + 1] <= t1 && err[b + 1] > stop) ++b;
  return fit_exponential_decay(t, err, t[a], t[b], s.fit_floor, s.fit_min_points);
}

std::optional<double> settling_time(const Eigen::VectorXd& t, const Eigen::MatrixXd& y, double ref, double band,
                                    double t0, double t1) {
  Eigen::Index last = -1, first = -1;
  for (Eigen::Index i = 0; i < t.size(); ++i)
    if (t[i] >= t0 && t[i] <= t1) {
      if (first < 0) first = i;
      last = i;
    }
  if (last < 0) return std::nullopt;
  auto inside = [&](Eigen::Index i) { return ((y.row(i).array() - ref).abs() <= band).all(); };
  if (!inside(last)) return std::nullopt;
  Eigen::Index i = last;
  while (i > first && inside(i - 1)) --i;
  return t[i] - t0;
}

std::vector<std::pair<double, std::string>> scenario_events(const RunData& run) {
  std::vector<std::pair<double, std::string>> out;
  if (run.meta.scenario_json.empty()) return out;
  const Scenario s = parse_scenario_text(run.meta.scenario_json, "run file attribute 'scenario'");
  for (const Event& e : s.events) out.emplace_back(e.time, std::string(to_string(e.kind)));
  return out;
}

RunSummary summarize(const RunData& run, const SummarySettings& settings) {
  settings.validate();
  RunSummary out;
  out.case_name = run.meta.case_name;
  out.policy = run.meta.policy;
  out.complete = run.complete;
  out.decisions = run.decisions;
  out.stats = run.stats;
  out.wall_time_s = run.wall_time_s;
  const Eigen::Index T = run.time.size();
  if (T == 0) return out;
  out.duration = run.time[T - 1];
  const int n = run.meta.n_dg;
  // Distinct event times, each with its kinds.
  std::vector<std::pair<double, std::vector<std::string>>> times;
  for (const auto& [t, k] : scenario_events(run)) {
    if (!times.empty() && times.back().first == t)
      times.back().second.push_back(k);
    else
      times.push_back({t, {k}});
  }
  const Eigen::MatrixXd share = run.p * run.meta.mp.asDiagonal();  // mp_k P_k, samples x DGs
  Eigen::VectorXd e_omega(T), e_v(T);
  for (Eigen::Index i = 0; i < T; ++i) {
    e_omega[i] = (run.omega.row(i).array() - run.meta.omega_ref).matrix().norm();
    e_v[i] = (run.v.row(i).array() - run.meta.v_ref).matrix().norm();
  }
  for (std::size_t k = 0; k < times.size(); ++k) {
    EventMetrics m;
    m.time = times[k].first;
    m.kinds = times[k].second;
    m.window_end = k + 1 < times.size() ? times[k + 1].first : run.time[T - 1];
    if (m.time > run.time[T - 1]) break;  // the run stopped before this event
    m.window_end = std::min(m.window_end, run.time[T - 1]);
    Eigen::Index i0 = -1, i1 = -1;
    for (Eigen::Index i = 0; i < T; ++i)
      if (run.time[i] >= m.time && run.time[i] <= m.window_end) {
        if (i0 < 0) i0 = i;
        i1 = i;
      }
    if (i0 < 0) continue;
    m.omega_nadir = std::numeric_limits<double>::infinity();
    m.omega_peak = -std::numeric_limits<double>::infinity();
    m.v_min = std::numeric_limits<double>::infinity();
    m.v_max = -std::numeric_limits<double>::infinity();
    m.rate_min = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = i0; i <= i1; ++i) {
      const double lo = run.omega.row(i).minCoeff(), hi = run.omega.row(i).maxCoeff();
      if (lo < m.omega_nadir) { m.omega_nadir = lo; m.omega_nadir_time = run.time[i]; }
      if (hi > m.omega_peak) { m.omega_peak = hi; m.omega_peak_time = run.time[i]; }
      m.v_min = std::min(m.v_min, run.v.row(i).minCoeff());
      m.v_max = std::max(m.v_max, run.v.row(i).maxCoeff());
      m.rate_min = std::min(m.rate_min, run.rate[i]);
    }
    m.rate_in_force = run.rate[i1];
    m.settling_omega = settling_time(run.time, run.omega, run.meta.omega_ref, settings.omega_band, m.time, m.window_end);
    m.settling_v = settling_time(run.time, run.v, run.meta.v_ref, settings.v_band, m.time, m.window_end);
    // Power sharing after the event has settled: the spread of mp_k P_k at the end of the window (the last sample
    // before the next event). Measured from the moment omega settled instead, it would catch the P transient that
    // outlasts the frequency one (on mg38 after a load step: ~18 % of the mean, against 0.02 % at the window end).
    // The last sample strictly before the next event (whichever side of the event a sample at the event time is
    // recorded on), or the run's last sample in the final window.
    Eigen::Index ie = i1;
    if (k + 1 < times.size() && ie > i0 && run.time[ie] >= m.window_end - 1e-12) --ie;
    m.sharing_after_settling = m.settling_omega.has_value() && m.settling_v.has_value();
    m.sharing_spread = share.row(ie).maxCoeff() - share.row(ie).minCoeff();
    const double mean = share.row(ie).cwiseAbs().sum() / std::max(1, n);
    m.sharing_spread_rel = mean > 0.0 ? m.sharing_spread / mean : 0.0;
    m.decay_omega = fit_tail_decay(run.time, e_omega, m.time, m.window_end, settings);
    m.decay_v = fit_tail_decay(run.time, e_v, m.time, m.window_end, settings);
    out.events.push_back(std::move(m));
  }
  return out;
}

namespace {
nlohmann::json opt(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }
nlohmann::json fit_json(const DecayFit& f) {
  if (!f.ok) return nullptr;
  return {{"rate", f.rate}, {"r2", f.r2}, {"t_begin", f.t_begin}, {"t_end", f.t_end}, {"points", f.points}};
}
}  // namespace

nlohmann::json to_json(const RunSummary& s) {
  nlohmann::json j;
  j["format"] = "pdma-run-summary";
  j["version"] = 1;
  j["case"] = s.case_name;
  j["policy"] = s.policy;
  j["complete"] = s.complete;
  j["duration"] = s.duration;
  j["solver"] = {{"steps", s.stats.steps},           {"rhs_evals", s.stats.rhs_evals},
                 {"jac_evals", s.stats.jac_evals},   {"lin_setups", s.stats.lin_setups},
                 {"err_test_fails", s.stats.err_test_fails}, {"reinits", s.stats.reinits},
                 {"wall_time_s", s.wall_time_s}};
  nlohmann::json ev = nlohmann::json::array();
  for (const auto& m : s.events) {
    ev.push_back({{"time", m.time},
                  {"window_end", m.window_end},
                  {"kinds", m.kinds},
                  {"omega_nadir", m.omega_nadir},
                  {"omega_nadir_time", m.omega_nadir_time},
                  {"omega_peak", m.omega_peak},
                  {"omega_peak_time", m.omega_peak_time},
                  {"V_min", m.v_min},
                  {"V_max", m.v_max},
                  {"settling_time_omega", opt(m.settling_omega)},
                  {"settling_time_V", opt(m.settling_v)},
                  {"sharing_spread", m.sharing_spread},
                  {"sharing_spread_rel", m.sharing_spread_rel},
                  {"sharing_after_settling", m.sharing_after_settling},
                  {"rate_in_force", m.rate_in_force},
                  {"rate_min", m.rate_min},
                  {"decay_omega", fit_json(m.decay_omega)},
                  {"decay_V", fit_json(m.decay_v)}});
  }
  j["events"] = ev;
  nlohmann::json dec = nlohmann::json::array();
  for (const auto& d : s.decisions) {
    nlohmann::json set = nlohmann::json::array();
    for (int i : d.set) set.push_back(i + 1);
    dec.push_back({{"time", d.time}, {"effective_time", d.effective_time}, {"policy", std::string(to_string(d.policy))},
                   {"set", set}, {"rate", d.rate}, {"lambda_min", d.lambda_min}, {"feasible", d.feasible},
                   {"latency_us", d.latency_us}, {"n_links", d.n_links}});
  }
  j["decisions"] = dec;
  return j;
}

}  // namespace pdma::simulation
