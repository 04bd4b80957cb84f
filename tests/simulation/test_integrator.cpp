// The CVODE wrapper on problems with known answers.
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <gtest/gtest.h>

#include "pdma/simulation/integrator.hpp"

namespace ps = pdma::simulation;

namespace {

// x' = A x with A = V diag(-1, -10, -1e3, -1e4) V^-1: stiffness ratio 1e4.
class LinearSystem final : public ps::OdeSystem {
 public:
  explicit LinearSystem(Eigen::MatrixXd A) : A_(std::move(A)) {}
  int size() const override { return static_cast<int>(A_.rows()); }
  std::vector<std::string> state_names() const override {
    std::vector<std::string> n;
    for (int i = 0; i < size(); ++i) n.push_back(std::string(1, 'x').append(std::to_string(i + 1)));
    return n;
  }
  void rhs(double, ps::ConstVectorMap x, ps::VectorMap dx) override { dx.noalias() = A_ * x; }
  void jacobian(double, ps::ConstVectorMap, ps::MatrixMap J) override { J = A_; }
  Eigen::MatrixXd A_;
};

Eigen::MatrixXd stiff_matrix() {
  Eigen::Matrix4d V;
  V << 1.0, 0.2, -0.3, 0.1,  //
      0.4, 1.0, 0.25, -0.2,  //
      -0.1, 0.3, 1.0, 0.35,  //
      0.2, -0.15, 0.1, 1.0;
  const Eigen::Vector4d d(-1.0, -10.0, -1.0e3, -1.0e4);
  return V * d.asDiagonal() * V.inverse();
}

// Robertson's chemical kinetics (Robertson 1966), the problem of SUNDIALS' cvRoberts_dns example:
//   y1' = -0.04 y1 + 1e4 y2 y3,  y2' = 0.04 y1 - 1e4 y2 y3 - 3e7 y2^2,  y3' = 3e7 y2^2,  y(0) = (1, 0, 0).
class Robertson final : public ps::OdeSystem {
 public:
  int size() const override { return 3; }
  std::vector<std::string> state_names() const override { return {"y1", "y2", "y3"}; }
  void rhs(double, ps::ConstVectorMap y, ps::VectorMap dy) override {
    dy[0] = -0.04 * y[0] + 1.0e4 * y[1] * y[2];
    dy[2] = 3.0e7 * y[1] * y[1];
    dy[1] = -dy[0] - dy[2];
  }
  void jacobian(double, ps::ConstVectorMap y, ps::MatrixMap J) override {
    J(0, 0) = -0.04;
    J(0, 1) = 1.0e4 * y[2];
    J(0, 2) = 1.0e4 * y[1];
    J(2, 1) = 6.0e7 * y[1];
    J(1, 0) = 0.04;
    J(1, 1) = -1.0e4 * y[2] - 6.0e7 * y[1];
    J(1, 2) = -1.0e4 * y[1];
  }
};

// x1' = -a (x1 - u), x2' = x1, with (a, u) changed between segments. Piecewise analytic solution:
//   x1(t) = u + (x1(t_k) - u) e^{-a (t - t_k)},  x2(t) = x2(t_k) + u (t - t_k) + (x1(t_k) - u)(1 - e^{-a(t-t_k)})/a.
// The rhs throws if CVODE evaluates it beyond the current segment's end (it must stop at the boundary).
class Relaxation final : public ps::OdeSystem {
 public:
  double a = 1.0, u = 0.0, t_end = 1e300;
  int size() const override { return 2; }
  std::vector<std::string> state_names() const override { return {"x1", "x2"}; }
  void rhs(double t, ps::ConstVectorMap x, ps::VectorMap dx) override {
    if (t > t_end * (1.0 + 1e-12)) throw std::runtime_error("evaluated past the segment end");
    dx[0] = -a * (x[0] - u);
    dx[1] = x[0];
  }
  void jacobian(double, ps::ConstVectorMap, ps::MatrixMap J) override {
    J(0, 0) = -a;
    J(1, 0) = 1.0;
  }
};

// x' = x^2, x(0) = 1: blows up at t = 1.
class BlowUp final : public ps::OdeSystem {
 public:
  int size() const override { return 2; }
  std::vector<std::string> state_names() const override { return {"calm", "runaway"}; }
  void rhs(double, ps::ConstVectorMap x, ps::VectorMap dx) override {
    dx[0] = -x[0];
    dx[1] = x[1] * x[1];
  }
  void jacobian(double, ps::ConstVectorMap x, ps::MatrixMap J) override {
    J(0, 0) = -1.0;
    J(1, 1) = 2.0 * x[1];
  }
};

class Thrower final : public ps::OdeSystem {
 public:
  int size() const override { return 1; }
  std::vector<std::string> state_names() const override { return {"only"}; }
  void rhs(double t, ps::ConstVectorMap x, ps::VectorMap dx) override {
    if (t > 0.5) throw std::runtime_error("load model out of range");
    dx[0] = -x[0];
  }
  void jacobian(double, ps::ConstVectorMap, ps::MatrixMap J) override { J(0, 0) = -1.0; }
};

}  // namespace

TEST(Integrator, StiffLinearSystemMatchesMatrixExponential) {
  LinearSystem sys(stiff_matrix());
  ps::IntegratorSettings s;
  s.rtol = 1e-9;
  s.atol = 1e-12;
  ps::Integrator integ(sys, s);
  const Eigen::Vector4d x0(1.0, -2.0, 0.5, 3.0);
  integ.reinit(0.0, x0);
  for (double t : {1e-4, 1e-3, 0.01, 0.1, 1.0, 3.0, 10.0}) {
    const Eigen::VectorXd x = integ.advance(t);
    const Eigen::VectorXd ref = (sys.A_ * t).exp() * x0;
    EXPECT_LT((x - ref).norm(), 1e-6 * std::max(ref.norm(), 1e-3)) << "t = " << t;
    EXPECT_DOUBLE_EQ(integ.t(), t);
  }
  const auto& st = integ.stats();
  EXPECT_GT(st.jac_evals, 0);
  EXPECT_GT(st.lin_setups, 0);
  EXPECT_GE(st.rhs_evals, st.steps);
  // An explicit method would need about |lambda_max| * T / 2 = 5e4 steps to stay stable to t = 10; BDF needs few.
  EXPECT_LT(st.steps, 3000);
}

TEST(Integrator, RobertsonMatchesPublishedValuesAtT40) {
  // Reference at t = 40, tabulated in the output listing of SUNDIALS' cvRoberts_dns example (Hindmarsh, Serban
  // et al., "Example Programs for CVODE"): y = (7.158017e-01, 9.185037e-06, 2.841892e-01), computed there with
  // rtol = 1e-4, so good to about 1e-4 relative. Copied to tests/data/simulation/robertson.txt.
  Robertson sys;
  ps::IntegratorSettings s;
  s.rtol = 1e-8;
  s.atol_vector = Eigen::Vector3d(1e-12, 1e-18, 1e-12);
  ps::Integrator integ(sys, s);
  integ.reinit(0.0, Eigen::Vector3d(1.0, 0.0, 0.0));
  for (double t : {0.4, 4.0, 40.0}) integ.advance(t);
  const Eigen::VectorXd& y = integ.x();
  EXPECT_NEAR(y[0], 7.158017e-01, 1e-4 * 7.158017e-01);
  EXPECT_NEAR(y[1], 9.185037e-06, 3e-4 * 9.185037e-06);
  EXPECT_NEAR(y[2], 2.841892e-01, 2e-4 * 2.841892e-01);
  EXPECT_NEAR(y.sum(), 1.0, 1e-9);  // mass conservation: the rhs sums to zero
  EXPECT_GT(integ.stats().jac_evals, 0);
}

TEST(Integrator, EventSegmentsWithParameterChangesMatchPiecewiseSolution) {
  Relaxation sys;
  ps::IntegratorSettings s;
  s.rtol = 1e-10;
  s.atol = 1e-12;
  ps::Integrator integ(sys, s);
  struct Segment { double t0, t1, a, u; };
  const std::vector<Segment> segs{{0.0, 0.7, 2.0, 1.0}, {0.7, 1.3, 50.0, -0.5}, {1.3, 3.0, 0.3, 2.0}};
  Eigen::Vector2d exact(0.25, 0.0);
  Eigen::VectorXd x = exact;
  long steps_before = 0;
  for (const auto& sg : segs) {
    sys.a = sg.a;
    sys.u = sg.u;
    sys.t_end = sg.t1;
    integ.reinit(sg.t0, x, sg.t1);
    const Eigen::Vector2d start = exact;
    for (int k = 1; k <= 10; ++k) {
      const double t = sg.t0 + (sg.t1 - sg.t0) * k / 10.0;
      x = integ.advance(t);
      const double e = std::exp(-sg.a * (t - sg.t0));
      const Eigen::Vector2d ref(sg.u + (start[0] - sg.u) * e,
                                start[1] + sg.u * (t - sg.t0) + (start[0] - sg.u) * (1.0 - e) / sg.a);
      EXPECT_NEAR(x[0], ref[0], 1e-8) << "t = " << t;
      EXPECT_NEAR(x[1], ref[1], 1e-8) << "t = " << t;
      if (k == 10) exact = ref;
    }
    EXPECT_GT(integ.stats().steps, steps_before);  // counters accumulate across CVodeReInit
    steps_before = integ.stats().steps;
  }
  EXPECT_EQ(integ.stats().reinits, 2);
  // reset_stats() restarts the counters, also across a later CVodeReInit.
  const long total = integ.stats().steps;
  integ.reset_stats();
  EXPECT_EQ(integ.stats().steps, 0);
  sys.t_end = 4.0;
  integ.reinit(3.0, x, 4.0);
  integ.advance(4.0);
  EXPECT_GT(integ.stats().steps, 0);
  EXPECT_LT(integ.stats().steps, total);
  EXPECT_EQ(integ.stats().reinits, 1);
}

TEST(Integrator, BlowUpFailsWithTimeFlagAndWorstStates) {
  BlowUp sys;
  ps::IntegratorSettings s;
  s.max_steps = 2000;
  ps::Integrator integ(sys, s);
  integ.reinit(0.0, Eigen::Vector2d(1.0, 1.0));
  try {
    integ.advance(2.0);
    FAIL() << "expected a SolverError";
  } catch (const ps::SolverError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("t = "), std::string::npos) << msg;
    EXPECT_EQ(e.flag().rfind("CV_", 0), 0u) << e.flag();
    EXPECT_NE(msg.find(e.flag()), std::string::npos) << msg;
    ASSERT_FALSE(e.worst_states().empty()) << msg;
    EXPECT_EQ(e.worst_states().front().name, "runaway") << msg;
    EXPECT_NE(msg.find("runaway"), std::string::npos);
    // The failure is near the singularity at t = 1, and the state kept is the last good one.
    EXPECT_GT(e.time(), 0.9);
    EXPECT_LE(e.time(), 1.0);
    EXPECT_DOUBLE_EQ(integ.t(), e.time());
    EXPECT_GT(integ.x()[1], 10.0);
  }
}

TEST(Integrator, ModelExceptionBecomesSolverErrorWithItsMessage) {
  Thrower sys;
  ps::Integrator integ(sys);
  integ.reinit(0.0, Eigen::VectorXd::Ones(1));
  EXPECT_NO_THROW(integ.advance(0.4));
  try {
    integ.advance(1.0);
    FAIL() << "expected a SolverError";
  } catch (const ps::SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("load model out of range"), std::string::npos) << e.what();
    EXPECT_LE(integ.t(), 0.5 + 1e-12);
    EXPECT_NEAR(integ.x()[0], std::exp(-integ.t()), 1e-5);
  }
}

TEST(Integrator, BadSettingsAndMisuseThrow) {
  LinearSystem sys(stiff_matrix());
  auto bad = [&](auto mutate, const char* field) {
    ps::IntegratorSettings s;
    mutate(s);
    try {
      ps::Integrator integ(sys, s);
      ADD_FAILURE() << "no error for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  bad([](auto& s) { s.rtol = 0.0; }, "rtol");
  bad([](auto& s) { s.atol = -1.0; }, "atol");
  bad([](auto& s) { s.atol_vector = Eigen::VectorXd::Ones(3); }, "atol_vector");
  bad([](auto& s) { s.max_order = 6; }, "max_order");
  bad([](auto& s) { s.max_step = std::nan(""); }, "max_step");
  ps::Integrator integ(sys);
  EXPECT_THROW(integ.advance(1.0), std::logic_error);
  EXPECT_THROW(integ.reinit(0.0, Eigen::VectorXd::Ones(3)), std::invalid_argument);
  integ.reinit(0.0, Eigen::VectorXd::Ones(4), 1.0);
  EXPECT_THROW(integ.advance(0.0), std::invalid_argument);
}
