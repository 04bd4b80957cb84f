// The run summary: metrics computed from the recorded series, per event window (from an event to the next one or
// the end): frequency nadir and peak, settling times back into a band around omega_ref / V_ref, the power-sharing
// spread max_k(mp_k P_k) - min_k(mp_k P_k) once settled (at the end of the window), the rate in force, and the measured exponential decay
// rate of the secondary-control error, to compare with Gc * lambda_min(L + C Psi) (eq. 30).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "pdma/simulation/run_file.hpp"

namespace pdma::simulation {

/// Tolerances of the metrics; validate() throws std::invalid_argument naming the field.
struct SummarySettings {
  double omega_band = 1e-4;  ///< p.u.: settled when every |omega_k - omega_ref| <= omega_band
  double v_band = 1e-3;      ///< p.u.: settled when every |V_k - V_ref| <= v_band
  double fit_upper = 0.3;    ///< decay fit starts when ||e|| first falls to fit_upper x its peak after the event
  double fit_lower = 1e-2;   ///< ... and ends when it falls to fit_lower x the peak (or at fit_floor, or the window end)
  double fit_floor = 1e-10;  ///< p.u.: errors below this are numerical noise and end the fit
  int fit_min_points = 5;
  void validate() const;
};

/// A least-squares fit log ||e(t)|| = a - rate * t over [t_begin, t_end].
struct DecayFit {
  bool ok = false;        ///< false when fewer than fit_min_points samples qualified
  double rate = 0.0;      ///< 1/s
  double r2 = 0.0;        ///< coefficient of determination of the log-linear fit
  double t_begin = 0.0;   ///< s
  double t_end = 0.0;     ///< s
  int points = 0;
};

/// Fits the decay of `err` (>= 0, one value per sample of `t`) on a log scale over the samples in [t0, t1] with
/// err > floor. Fewer than `min_points` samples give ok = false.
DecayFit fit_exponential_decay(const Eigen::VectorXd& t, const Eigen::VectorXd& err, double t0, double t1, double floor,
                               int min_points = 5);
/// The decay of err after its peak in [t0, t1]: the fit window runs from where err first falls to upper x peak to
/// where it falls to lower x peak (or below floor), as in SummarySettings.
DecayFit fit_tail_decay(const Eigen::VectorXd& t, const Eigen::VectorXd& err, double t0, double t1,
                        const SummarySettings& s);

/// Settling time: the first sample time ts in [t0, t1] from which every column of `y` stays within `band` of `ref`
/// up to t1; returns ts - t0, or nothing when the last sample in the window is outside the band.
std::optional<double> settling_time(const Eigen::VectorXd& t, const Eigen::MatrixXd& y, double ref, double band,
                                    double t0, double t1);

/// Metrics of one event window.
struct EventMetrics {
  double time = 0.0;                     ///< s, the event
  double window_end = 0.0;               ///< s, the next event or the end of the run
  std::vector<std::string> kinds;        ///< the events at this time ("load", "link_failure", ...)
  double omega_nadir = 0.0, omega_nadir_time = 0.0;  ///< lowest DG frequency in the window (p.u., s)
  double omega_peak = 0.0, omega_peak_time = 0.0;    ///< highest
  double v_min = 0.0, v_max = 0.0;                   ///< DG voltage extremes (p.u.)
  std::optional<double> settling_omega;  ///< s after the event; nothing if not settled by window_end
  std::optional<double> settling_v;
  double sharing_spread = 0.0;           ///< max_k - min_k of mp_k*P_k at window_end (the settled sharing)
  double sharing_spread_rel = 0.0;       ///< sharing_spread / mean |mp*P| at window_end
  bool sharing_after_settling = false;   ///< true when omega and V had both settled by window_end
  double rate_in_force = 0.0;            ///< Gc lambda_min of the set in force at window_end (1/s)
  double rate_min = 0.0;                 ///< lowest rate in force during the window
  DecayFit decay_omega;                  ///< decay of ||omega - omega_ref||_2 over the DGs
  DecayFit decay_v;                      ///< decay of ||V - V_ref||_2
};

/// Metrics of a whole run.
struct RunSummary {
  std::string case_name, policy;
  bool complete = false;
  double duration = 0.0;
  std::vector<EventMetrics> events;
  std::vector<Decision> decisions;
  IntegratorStats stats;
  double wall_time_s = 0.0;
};

/// Event times (and kinds) of the scenario stored in `run` (its "scenario" attribute).
std::vector<std::pair<double, std::string>> scenario_events(const RunData& run);

/// Computes the summary of a run, one window per distinct event time of its scenario.
RunSummary summarize(const RunData& run, const SummarySettings& settings = {});
/// The summary as JSON (DG ids 1-based; absent settling times are null).
nlohmann::json to_json(const RunSummary& s);

}  // namespace pdma::simulation
