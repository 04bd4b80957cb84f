// Numerical guards: non-finite numbers are refused where they enter (JSON literals beyond the double range, NaN/Inf
// in HDF5 float columns and attributes), and the numerical failures inside pdma are reported with context: a
// diverged power flow (iteration, worst mismatches), an ill-conditioned Newton matrix (condition estimate), a CVODE
// failure (time, flag, worst states).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/datafile/dataset.hpp"
#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/power_flow.hpp"
#include "pdma/simulation/integrator.hpp"
#include "pdma/simulation/ode_system.hpp"

namespace {

namespace fs = std::filesystem;
namespace mg = pdma::microgrid;
namespace ps = pdma::simulation;

const fs::path kSrc = PDMA_SOURCE_DIR;

std::string error_of(auto&& f) {
  try {
    f();
  } catch (const pdma::InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(JsonEdge, NumberBeyondDoubleRangeIsRefusedWithItsPosition) {
  // nlohmann::json throws out_of_range (not parse_error) for 1e400; the strict reader turns it into an InputError.
  const std::string msg = error_of([] { (void)pdma::io::parse_json_text("{\n \"a\": [1, 1e400]\n}", "x.json"); });
  EXPECT_NE(msg.find("x.json: number '1e400' at line 2, column 11"), std::string::npos) << msg;
  EXPECT_NE(msg.find("finite"), std::string::npos) << msg;
  const std::string neg = error_of([] { (void)pdma::io::parse_json_text("[-1e999]", "y.json"); });
  EXPECT_NE(neg.find("y.json: number '-1e999' at line 1, column 2"), std::string::npos) << neg;
  // Underflow is not an error: 1e-400 reads as 0 (finite).
  EXPECT_EQ(pdma::io::parse_json_text("[1e-400]", "z.json")[0].get<double>(), 0.0);
}

TEST(Hdf5Edge, NanAndInfInDatasetFloatsAreRefusedNamingTheColumnAndRow) {
  const fs::path bad = kSrc / "tests/data/bad/dataset-h5";
  std::string msg = error_of([&] {
    const pdma::dataset::DatasetReader r(bad / "rate_nan.h5");
    (void)r.read(0, r.n_samples());
  });
  EXPECT_NE(msg.find("dataset 'rate' row 3"), std::string::npos) << msg;
  msg = error_of([&] {
    const pdma::dataset::DatasetReader r(bad / "laplacian_inf.h5");
    (void)r.read(0, r.n_samples());
  });
  // Element 12 of a [S, 10] float32 column (N = 4): row 1, column 2.
  EXPECT_NE(msg.find("dataset 'laplacian' row 1, column 2"), std::string::npos) << msg;
  msg = error_of([&] { (void)pdma::dataset::DatasetReader(bad / "ws_p_nan.h5"); });
  EXPECT_NE(msg.find("'ws_p': expected a finite number"), std::string::npos) << msg;
  msg = error_of([&] { (void)pdma::dataset::DatasetReader(bad / "rho_star_inf.h5"); });
  EXPECT_NE(msg.find("'rho_star': expected a finite number"), std::string::npos) << msg;
}

nlohmann::json dg4() { return pdma::io::read_json_file(kSrc / "cases/dg4.json"); }

/// The first number after "worst mismatches [p.u.]: NAME = " in a power-flow message.
double first_worst(const std::string& msg) {
  const auto at = msg.find("worst mismatches [p.u.]:");
  if (at == std::string::npos) return std::nan("");
  const auto eq = msg.find(" = ", at);
  return eq == std::string::npos ? std::nan("") : std::strtod(msg.c_str() + eq + 3, nullptr);
}

TEST(PowerFlowGuard, DivergedSolveReportsIterationAndWorstMismatches) {
  // dg4 with both loads 1000 times heavier (3 + j2 ohm -> 3 + j2 mohm): no operating point exists.
  nlohmann::json j = dg4();
  for (auto& l : j["loads"]) {
    l["R"] = l["R"].get<double>() * 1e-3;
    l["X"] = l["X"].get<double>() * 1e-3;
  }
  const mg::Case c = mg::parse_case(j, "heavy-dg4");
  mg::PowerFlowOptions opt;
  opt.mode = mg::PowerFlowMode::Primary;
  const mg::PowerFlowResult r = mg::solve_power_flow(c, opt);
  ASSERT_FALSE(r.converged);
  EXPECT_NE(r.message.find("not converged"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("iteration"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("P[bus "), std::string::npos) << r.message;
  // The largest mismatch named first is the residual the result reports (infinity norm of the last iterate).
  EXPECT_NEAR(std::abs(first_worst(r.message)), r.residual, 1e-5 * (1.0 + r.residual)) << r.message;
  EXPECT_GT(r.residual, opt.tolerance);
}

TEST(PowerFlowGuard, NearShortLineGivesIllConditionedJacobianWithEstimate) {
  // A 1e-18 ohm tie between buses 1 and 2 (a modelling slip: a short) next to ohm-range lines: the Newton matrix
  // mixes entries ~1e21 and ~1, its reciprocal condition (~1e-19) is below rounding level, and the solve says so
  // instead of taking a meaningless step.
  nlohmann::json j = dg4();
  j["lines"][0]["R"] = 0.0;
  j["lines"][0]["X"] = 1e-18;
  const mg::Case c = mg::parse_case(j, "short-dg4");
  mg::PowerFlowOptions opt;
  opt.mode = mg::PowerFlowMode::Primary;
  const mg::PowerFlowResult r = mg::solve_power_flow(c, opt);
  ASSERT_FALSE(r.converged);
  EXPECT_NE(r.message.find("ill-conditioned Jacobian at iteration"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("reciprocal condition estimate"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("worst mismatches"), std::string::npos) << r.message;
}

TEST(PowerFlowGuard, ShippedCasesStillConvergeWithTheConditionCheck) {
  for (const char* name : {"cases/dg4.json", "cases/mg38.json", "cases/mg38-5dg.json"}) {
    const mg::Case c = mg::load_case(kSrc / name);
    for (auto mode : {mg::PowerFlowMode::Secondary, mg::PowerFlowMode::Primary}) {
      mg::PowerFlowOptions opt;
      opt.mode = mode;
      const mg::PowerFlowResult r = mg::solve_power_flow(c, opt);
      EXPECT_TRUE(r.converged) << name << ": " << r.message;
    }
  }
}

/// dx/dt = -x, except that from t = 0.5 s on the model returns NaN for state "broken" (a model bug or an
/// out-of-range table lookup): the integrator must stop near 0.5 s with the time, the CVODE flag and states named.
class NanAfterHalfSecond final : public ps::OdeSystem {
 public:
  int size() const override { return 2; }
  std::vector<std::string> state_names() const override { return {"healthy", "broken"}; }
  void rhs(double t, ps::ConstVectorMap x, ps::VectorMap dx) override {
    dx = -x;
    if (t >= 0.5) dx[1] = std::numeric_limits<double>::quiet_NaN();
  }
  void jacobian(double, ps::ConstVectorMap, ps::MatrixMap J) override { J = -Eigen::MatrixXd::Identity(2, 2); }
};

TEST(CvodeGuard, NonFiniteRightHandSideFailsWithTimeFlagAndStates) {
  NanAfterHalfSecond sys;
  ps::Integrator integ(sys);
  integ.reinit(0.0, Eigen::Vector2d(1.0, 2.0));
  try {
    integ.advance(1.0);
    FAIL() << "expected a SolverError";
  } catch (const ps::SolverError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("t = "), std::string::npos) << msg;
    EXPECT_EQ(e.flag().rfind("CV_", 0), 0u) << e.flag();
    EXPECT_FALSE(e.worst_states().empty()) << msg;
    EXPECT_GT(e.time(), 0.4) << msg;
    EXPECT_LE(e.time(), 0.5 + 1e-9) << msg;
    // The last good state is kept and is the exact solution there.
    EXPECT_TRUE(integ.x().allFinite());
    EXPECT_NEAR(integ.x()[0], std::exp(-integ.t()), 1e-4);
  }
}

}  // namespace
