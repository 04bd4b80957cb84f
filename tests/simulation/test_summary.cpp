// Each summary metric on synthetic series with known answers.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "pdma/simulation/scenario.hpp"
#include "pdma/simulation/summary.hpp"

namespace ps = pdma::simulation;

namespace {

// Three DGs, 1 ms samples on [0, 4] s, one load event at t = 1 s and one at t = 3 s.
//   omega_k(t) = 1 - A_k e^{-r (t - 1)} for 1 <= t < 3 (A = 2e-3, 1e-3, 5e-4; r = 7.5 1/s), 1 before;
//   V_k(t) = 1 + 4e-3 e^{-2 (t - 1)};  mp_k P_k = 0.01 + d_k e^{-5 (t - 1)} with d = (0, 1e-3, -1e-3).
ps::RunData synthetic() {
  ps::RunData d;
  d.meta.n_dg = 3;
  d.meta.mp = Eigen::Vector3d(1e-3, 2e-3, 4e-3);
  d.meta.nq = Eigen::Vector3d::Constant(0.02);
  d.meta.case_name = "synthetic";
  d.meta.policy = "fixed";
  ps::Scenario s = ps::default_scenario(4.0);
  ps::Event e;
  e.kind = ps::EventKind::load_change;
  e.nodes = {2};
  e.multiplier = 0.5;
  e.time = 1.0;
  s.events.push_back(e);
  e.time = 3.0;
  s.events.push_back(e);
  d.meta.scenario_json = ps::to_json(s).dump();
  const int T = 4001;
  d.time.resize(T);
  d.omega.resize(T, 3);
  d.v.resize(T, 3);
  d.p.resize(T, 3);
  d.rate = Eigen::VectorXd::Constant(T, 10.0);
  const double A[3] = {2e-3, 1e-3, 5e-4}, dd[3] = {0.0, 1e-3, -1e-3};
  for (int i = 0; i < T; ++i) {
    const double t = i * 1e-3;
    d.time[i] = t;
    const double tau = t - 1.0;
    for (int k = 0; k < 3; ++k) {
      const bool in = t >= 1.0 && t < 3.0;
      d.omega(i, k) = in ? 1.0 - A[k] * std::exp(-7.5 * tau) : 1.0;
      d.v(i, k) = in ? 1.0 + 4e-3 * std::exp(-2.0 * tau) : 1.0;
      d.p(i, k) = (0.01 + (in ? dd[k] * std::exp(-5.0 * tau) : 0.0)) / d.meta.mp[k];
    }
    if (t >= 2.0) d.rate[i] = 12.5;
  }
  return d;
}

}  // namespace

TEST(Summary, DecayFitRecoversAKnownRate) {
  Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(501, 0.0, 1.0);
  Eigen::VectorXd e = (3e-4 * (-11.25 * t.array()).exp()).matrix();
  const ps::DecayFit f = ps::fit_exponential_decay(t, e, 0.1, 0.9, 0.0);
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.rate, 11.25, 1e-9);
  EXPECT_NEAR(f.r2, 1.0, 1e-12);
  EXPECT_EQ(f.points, 401);
  // Two modes: the tail fit after the fast one has gone finds the slow rate.
  Eigen::VectorXd two = (1e-3 * (-4.0 * t.array()).exp() + 2e-3 * (-60.0 * t.array()).exp()).matrix();
  ps::SummarySettings s;
  s.fit_upper = 0.2;
  s.fit_lower = 1e-2;
  const ps::DecayFit g = ps::fit_tail_decay(t, two, 0.0, 1.0, s);
  ASSERT_TRUE(g.ok);
  EXPECT_NEAR(g.rate, 4.0, 0.04);
  // Too few points, or everything below the floor.
  EXPECT_FALSE(ps::fit_exponential_decay(t, e, 0.1, 0.105, 0.0).ok);
  EXPECT_FALSE(ps::fit_exponential_decay(t, e, 0.0, 1.0, 1.0).ok);
}

TEST(Summary, SettlingTimeMatchesTheAnalyticCrossing) {
  Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(2001, 0.0, 2.0);
  Eigen::MatrixXd y(2001, 2);
  for (int i = 0; i < 2001; ++i) {
    y(i, 0) = 1.0 + 1e-2 * std::exp(-5.0 * t[i]);
    y(i, 1) = 1.0 - 1e-3 * std::exp(-5.0 * t[i]);
  }
  // |y - 1| <= 1e-4 once 1e-2 e^{-5t} <= 1e-4: t = ln(100)/5 = 0.92103 s; on a 1 ms grid, the next sample.
  const auto ts = ps::settling_time(t, y, 1.0, 1e-4, 0.0, 2.0);
  ASSERT_TRUE(ts.has_value());
  EXPECT_NEAR(*ts, std::log(100.0) / 5.0, 1e-3);
  EXPECT_GE(*ts, std::log(100.0) / 5.0);
  EXPECT_FALSE(ps::settling_time(t, y, 1.0, 1e-4, 0.0, 0.5).has_value());  // not settled by 0.5 s
  EXPECT_NEAR(*ps::settling_time(t, y, 1.0, 2e-2, 0.0, 2.0), 0.0, 1e-12);  // inside from the start
}

TEST(Summary, EventMetricsOfASyntheticRun) {
  const ps::RunSummary s = ps::summarize(synthetic());
  ASSERT_EQ(s.events.size(), 2u);
  const ps::EventMetrics& m = s.events[0];
  EXPECT_DOUBLE_EQ(m.time, 1.0);
  EXPECT_DOUBLE_EQ(m.window_end, 3.0);
  EXPECT_DOUBLE_EQ(m.omega_nadir, 1.0 - 2e-3);  // DG1 at the event
  EXPECT_DOUBLE_EQ(m.omega_nadir_time, 1.0);
  EXPECT_NEAR(m.omega_peak, 1.0 - 5e-4 * std::exp(-7.5 * 2.0), 1e-9);  // DG3 at the end of the window
  // omega settles when 2e-3 e^{-7.5 tau} <= 1e-4: tau = ln(20)/7.5 = 0.39943 s.
  ASSERT_TRUE(m.settling_omega.has_value());
  EXPECT_NEAR(*m.settling_omega, std::log(20.0) / 7.5, 1.1e-3);
  // V settles when 4e-3 e^{-2 tau} <= 1e-3: tau = ln(4)/2 = 0.69315 s.
  ASSERT_TRUE(m.settling_v.has_value());
  EXPECT_NEAR(*m.settling_v, std::log(4.0) / 2.0, 1.1e-3);
  // Sharing spread once settled: at the window's last sample (t = 2.999 s, tau = 1.999 s), 2e-3 e^{-5 tau}; not the
  // larger value 2e-3 e^{-5 x 0.39943} = 2.7e-4 of the moment omega settled.
  EXPECT_TRUE(m.sharing_after_settling);
  EXPECT_NEAR(m.sharing_spread, 2e-3 * std::exp(-5.0 * 1.999), 1e-9);
  EXPECT_NEAR(m.sharing_spread_rel, m.sharing_spread / (0.01 + 0.0 * 1e-3), 2e-5 / 0.01);
  // The rate in force at the window end and its minimum over the window.
  EXPECT_DOUBLE_EQ(m.rate_in_force, 12.5);
  EXPECT_DOUBLE_EQ(m.rate_min, 10.0);
  // Decay of ||omega - 1||: every DG decays at 7.5 1/s, so the norm does too.
  ASSERT_TRUE(m.decay_omega.ok);
  EXPECT_NEAR(m.decay_omega.rate, 7.5, 1e-6);
  ASSERT_TRUE(m.decay_v.ok);
  EXPECT_NEAR(m.decay_v.rate, 2.0, 1e-6);
  // The second window is flat: settled at once, nothing to fit.
  EXPECT_NEAR(*s.events[1].settling_omega, 0.0, 1e-12);
  EXPECT_FALSE(s.events[1].decay_omega.ok);
  const nlohmann::json j = ps::to_json(s);
  EXPECT_EQ(j["format"], "pdma-run-summary");
  EXPECT_TRUE(j["events"][1]["decay_omega"].is_null());
}

TEST(Summary, BadSettingsThrow) {
  ps::SummarySettings s;
  s.fit_lower = 0.5;
  EXPECT_THROW(ps::summarize(synthetic(), s), std::invalid_argument);
  s = {};
  s.omega_band = 0.0;
  EXPECT_THROW(ps::summarize(synthetic(), s), std::invalid_argument);
}
