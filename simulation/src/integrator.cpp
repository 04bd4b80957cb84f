// CVODE wrapper. Call order as in the SUNDIALS CVODE examples: context, vector, CVodeCreate(CV_BDF), CVodeInit,
// scalar rtol + vector abstol, dense matrix + dense linear solver, Jacobian function, user data; then CVodeReInit
// at each segment boundary and a loop of CVode(..., CV_NORMAL). Only the API shared by SUNDIALS 6.4 and 7.x.
#include "pdma/simulation/integrator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <numeric>
#include <sstream>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.hpp>
#include <sundials/sundials_version.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>

namespace pdma::simulation {

void IntegratorSettings::validate() const {
  auto bad = [](const std::string& field, double value, const char* expected) {
    std::ostringstream os;
    os << "integrator settings: field '" << field << "' = " << value << ": expected " << expected;
    throw std::invalid_argument(os.str());
  };
  if (!(std::isfinite(rtol) && rtol > 0.0 && rtol < 1.0)) bad("rtol", rtol, "a number in (0, 1)");
  if (!(std::isfinite(atol) && atol > 0.0)) bad("atol", atol, "a finite number > 0");
  for (Eigen::Index i = 0; i < atol_vector.size(); ++i)
    if (!(std::isfinite(atol_vector[i]) && atol_vector[i] > 0.0))
      bad("atol_vector[" + std::to_string(i) + "]", atol_vector[i], "a finite number > 0");
  if (!(std::isfinite(max_step) && max_step >= 0.0)) bad("max_step", max_step, "a finite number >= 0 (0: no limit)");
  if (!(std::isfinite(initial_step) && initial_step >= 0.0))
    bad("initial_step", initial_step, "a finite number >= 0 (0: automatic)");
  if (max_steps < 1) bad("max_steps", static_cast<double>(max_steps), "an integer >= 1");
  if (max_order < 1 || max_order > 5) bad("max_order", max_order, "an integer in 1..5");
  if (worst_states < 0) bad("worst_states", worst_states, "an integer >= 0");
}

SolverError::SolverError(std::string message, std::string flag, double time, std::vector<WorstState> worst)
    : std::runtime_error(std::move(message)), flag_(std::move(flag)), time_(time), worst_(std::move(worst)) {}

namespace {
std::string flag_name(long flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string out = name ? name : ("flag " + std::to_string(flag));
  std::free(name);  // CVodeGetReturnFlagName returns malloc'ed text
  return out;
}
}  // namespace

struct Integrator::Impl {
  sundials::Context ctx;  // destroyed last
  N_Vector y = nullptr;
  N_Vector abstol = nullptr;
  N_Vector work = nullptr;  // error weights / local errors on failure
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  void* mem = nullptr;
  OdeSystem* system = nullptr;
  int n = 0;
  std::exception_ptr callback_error;  // an exception thrown by the system inside a callback
  IntegratorStats base;               // counters accumulated over previous segments (CVodeReInit resets CVODE's)
  IntegratorStats accumulated;        // base + the current segment's CVODE counters
  // Sparse mode: the system's dense Jacobian is evaluated into `dense`, then stored in CSC form on the union of
  // every non-zero pattern seen so far plus the diagonal (KLU's symbolic factorisation is redone when it grows).
  bool sparse = false;
  Eigen::MatrixXd dense;
  std::vector<char> pattern;  // n * n, column-major: 1 = in the stored pattern
  bool pattern_grew = false;

  ~Impl() {
    if (mem) CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (A) SUNMatDestroy(A);
    if (work) N_VDestroy(work);
    if (abstol) N_VDestroy(abstol);
    if (y) N_VDestroy(y);
  }

  static int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
    auto* self = static_cast<Impl*>(user);
    try {
      self->system->rhs(t, ConstVectorMap(N_VGetArrayPointer(y), self->n), VectorMap(N_VGetArrayPointer(ydot), self->n));
      for (int i = 0; i < self->n; ++i)
        if (!std::isfinite(N_VGetArrayPointer(ydot)[i])) return 1;  // recoverable: CVODE retries with a smaller step
    } catch (...) {
      self->callback_error = std::current_exception();
      return -1;
    }
    return 0;
  }

  int jac_sparse(double t, N_Vector y, SUNMatrix J);

  static int jac(sunrealtype t, N_Vector y, N_Vector /*fy*/, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(user);
    if (self->sparse) return self->jac_sparse(t, y, J);
    try {
      // SUNDIALS dense storage is column-major with leading dimension = rows, as Eigen's default.
      MatrixMap Jm(SUNDenseMatrix_Data(J), self->n, self->n);
      self->system->jacobian(t, ConstVectorMap(N_VGetArrayPointer(y), self->n), Jm);
      if (!Jm.allFinite()) return 1;
    } catch (...) {
      self->callback_error = std::current_exception();
      return -1;
    }
    return 0;
  }
};

int Integrator::Impl::jac_sparse(double t, N_Vector y, SUNMatrix J) {
  try {
    const int nn = n;
    dense.setZero();
    MatrixMap Jm(dense.data(), nn, nn);
    system->jacobian(t, ConstVectorMap(N_VGetArrayPointer(y), nn), Jm);
    if (!Jm.allFinite()) return 1;
    sunindextype nnz = 0;
    bool grew = false;
    for (int j = 0; j < nn; ++j)
      for (int i = 0; i < nn; ++i) {
        char& p = pattern[static_cast<std::size_t>(j) * nn + i];
        if (!p && (dense(i, j) != 0.0 || i == j)) {
          p = 1;
          grew = true;
        }
        nnz += p;
      }
    if (SUNSparseMatrix_NNZ(J) < nnz && SUNSparseMatrix_Reallocate(J, nnz) != 0) return -1;
    sunindextype* colptr = SUNSparseMatrix_IndexPointers(J);
    sunindextype* rows = SUNSparseMatrix_IndexValues(J);
    sunrealtype* data = SUNSparseMatrix_Data(J);
    sunindextype k = 0;
    for (int j = 0; j < nn; ++j) {
      colptr[j] = k;
      for (int i = 0; i < nn; ++i)
        if (pattern[static_cast<std::size_t>(j) * nn + i]) {
          rows[k] = i;
          data[k] = dense(i, j);
          ++k;
        }
    }
    colptr[nn] = k;
    if (grew) pattern_grew = true;
    if (pattern_grew && LS) {
      // New structure: KLU must analyse again before its next factorisation (the setup that follows this call).
      if (SUNLinSol_KLUReInit(LS, A, nnz, SUNKLU_REINIT_PARTIAL) != 0) return -1;
      pattern_grew = false;
    }
  } catch (...) {
    callback_error = std::current_exception();
    return -1;
  }
  return 0;
}

namespace {
void check(int flag, const char* call) {
  if (flag < 0) throw std::runtime_error(std::string("CVODE: ") + call + " failed: " + flag_name(flag));
}
}  // namespace

Integrator::Integrator(OdeSystem& system, const IntegratorSettings& settings)
    : system_(system), settings_(settings), impl_(std::make_unique<Impl>()) {
  settings_.validate();
  const int n = system_.size();
  if (n < 1) throw std::invalid_argument("integrator: the ODE system has size " + std::to_string(n) + ", expected >= 1");
  names_ = system_.state_names();
  if (static_cast<int>(names_.size()) != n)
    throw std::invalid_argument("integrator: the ODE system names " + std::to_string(names_.size()) +
                                " states but has size " + std::to_string(n));
  if (settings_.atol_vector.size() != 0 && settings_.atol_vector.size() != n)
    throw std::invalid_argument("integrator settings: field 'atol_vector' has " +
                                std::to_string(settings_.atol_vector.size()) + " entries, expected " +
                                std::to_string(n) + " (the system size) or none");
  x_ = Eigen::VectorXd::Zero(n);
  Impl& m = *impl_;
  m.system = &system_;
  m.n = n;
  m.y = N_VNew_Serial(n, m.ctx);
  m.abstol = N_VNew_Serial(n, m.ctx);
  m.work = N_VNew_Serial(n, m.ctx);
  if (!m.y || !m.abstol || !m.work) throw std::runtime_error("CVODE: N_VNew_Serial failed");
  N_VConst(0.0, m.y);
  for (int i = 0; i < n; ++i)
    N_VGetArrayPointer(m.abstol)[i] = settings_.atol_vector.size() ? settings_.atol_vector[i] : settings_.atol;

  m.mem = CVodeCreate(CV_BDF, m.ctx);
  if (!m.mem) throw std::runtime_error("CVODE: CVodeCreate failed");
#if SUNDIALS_VERSION_MAJOR < 7
  check(CVodeSetErrFile(m.mem, nullptr), "CVodeSetErrFile");  // errors become exceptions, not stderr text
#endif
  check(CVodeInit(m.mem, &Impl::rhs, 0.0, m.y), "CVodeInit");
  check(CVodeSVtolerances(m.mem, settings_.rtol, m.abstol), "CVodeSVtolerances");
  m.sparse = settings_.linear_solver == LinearSolverKind::sparse ||
             (settings_.linear_solver == LinearSolverKind::automatic && n > kSparseThreshold);
  if (m.sparse) {
    m.dense = Eigen::MatrixXd::Zero(n, n);
    m.pattern.assign(static_cast<std::size_t>(n) * n, 0);
    for (int i = 0; i < n; ++i) m.pattern[static_cast<std::size_t>(i) * n + i] = 1;
    m.A = SUNSparseMatrix(n, n, std::max<sunindextype>(4 * n, 1), CSC_MAT, m.ctx);
    if (!m.A) throw std::runtime_error("CVODE: SUNSparseMatrix failed");
    m.LS = SUNLinSol_KLU(m.y, m.A, m.ctx);
    if (!m.LS) throw std::runtime_error("CVODE: SUNLinSol_KLU failed");
  } else {
    m.A = SUNDenseMatrix(n, n, m.ctx);
    if (!m.A) throw std::runtime_error("CVODE: SUNDenseMatrix failed");
    m.LS = SUNLinSol_Dense(m.y, m.A, m.ctx);
    if (!m.LS) throw std::runtime_error("CVODE: SUNLinSol_Dense failed");
  }
  check(CVodeSetLinearSolver(m.mem, m.LS, m.A), "CVodeSetLinearSolver");
  check(CVodeSetJacFn(m.mem, &Impl::jac), "CVodeSetJacFn");
  check(CVodeSetUserData(m.mem, &m), "CVodeSetUserData");
  check(CVodeSetMaxNumSteps(m.mem, settings_.max_steps), "CVodeSetMaxNumSteps");
  check(CVodeSetMaxOrd(m.mem, settings_.max_order), "CVodeSetMaxOrd");
  check(CVodeSetMaxStep(m.mem, settings_.max_step), "CVodeSetMaxStep");
  check(CVodeSetInitStep(m.mem, settings_.initial_step), "CVodeSetInitStep");
}

Integrator::~Integrator() = default;

bool Integrator::sparse() const noexcept { return impl_->sparse; }

void Integrator::reinit(double t, const Eigen::Ref<const Eigen::VectorXd>& x, double t_stop) {
  Impl& m = *impl_;
  if (x.size() != m.n)
    throw std::invalid_argument("integrator: reinit with a state of size " + std::to_string(x.size()) +
                                ", expected " + std::to_string(m.n));
  if (!std::isfinite(t)) throw std::invalid_argument("integrator: reinit at a non-finite time");
  if (!x.allFinite()) throw std::invalid_argument("integrator: reinit with a non-finite state");
  if (!(t_stop > t)) throw std::invalid_argument("integrator: stop time must be later than the start time");
  update_stats();
  m.base = m.accumulated;
  x_ = x;
  t_ = t;
  std::copy(x_.data(), x_.data() + m.n, N_VGetArrayPointer(m.y));
  check(CVodeReInit(m.mem, t, m.y), "CVodeReInit");
  // SUNDIALS 6.4 has no CVodeClearStopTime: an unbounded segment gets a stop time far beyond any simulation.
  check(CVodeSetStopTime(m.mem, std::isfinite(t_stop) ? t_stop : t + 1e300), "CVodeSetStopTime");
  if (reinit_count_ > 0) ++m.base.reinits;
  ++reinit_count_;
  update_stats();
}

const Eigen::VectorXd& Integrator::advance(double t_out) {
  Impl& m = *impl_;
  if (reinit_count_ == 0) throw std::logic_error("integrator: advance() before reinit()");
  if (!(t_out > t_)) {
    std::ostringstream os;
    os << "integrator: output time " << t_out << " is not after the current time " << t_;
    throw std::invalid_argument(os.str());
  }
  sunrealtype t_ret = t_;
  m.callback_error = nullptr;
  const int flag = CVode(m.mem, t_out, m.y, &t_ret, CV_NORMAL);
  std::copy(N_VGetArrayPointer(m.y), N_VGetArrayPointer(m.y) + m.n, x_.data());
  t_ = t_ret;
  update_stats();
  if (flag < 0) fail(flag, "CVode");
  return x_;
}

void Integrator::update_stats() {
  Impl& m = *impl_;
  if (reinit_count_ == 0) return;
  long v = 0;
  IntegratorStats s = m.base;
  check(CVodeGetNumSteps(m.mem, &v), "CVodeGetNumSteps");
  s.steps += v;
  check(CVodeGetNumRhsEvals(m.mem, &v), "CVodeGetNumRhsEvals");
  s.rhs_evals += v;
  check(CVodeGetNumJacEvals(m.mem, &v), "CVodeGetNumJacEvals");
  s.jac_evals += v;
  check(CVodeGetNumLinSolvSetups(m.mem, &v), "CVodeGetNumLinSolvSetups");
  s.lin_setups += v;
  check(CVodeGetNumErrTestFails(m.mem, &v), "CVodeGetNumErrTestFails");
  s.err_test_fails += v;
  check(CVodeGetNumNonlinSolvIters(m.mem, &v), "CVodeGetNumNonlinSolvIters");
  s.nonlin_iters += v;
  check(CVodeGetNumNonlinSolvConvFails(m.mem, &v), "CVodeGetNumNonlinSolvConvFails");
  s.nonlin_conv_fails += v;
  sunrealtype h = 0.0;
  if (CVodeGetLastStep(m.mem, &h) == CV_SUCCESS) s.last_step = h;
  int q = 0;
  if (CVodeGetLastOrder(m.mem, &q) == CV_SUCCESS) s.last_order = q;
  m.accumulated = s;
  stats_ = s;
  stats_.steps -= offset_.steps;
  stats_.rhs_evals -= offset_.rhs_evals;
  stats_.jac_evals -= offset_.jac_evals;
  stats_.lin_setups -= offset_.lin_setups;
  stats_.err_test_fails -= offset_.err_test_fails;
  stats_.nonlin_iters -= offset_.nonlin_iters;
  stats_.nonlin_conv_fails -= offset_.nonlin_conv_fails;
  stats_.reinits -= offset_.reinits;
}

void Integrator::reset_stats() {
  update_stats();
  offset_ = impl_->accumulated;
  stats_ = {};
}

void Integrator::fail(int flag, const char* call) {
  Impl& m = *impl_;
  std::vector<WorstState> worst;
  // Weighted local error |e_i| w_i of the last attempted step: the states that made the step fail.
  std::vector<double> w(static_cast<std::size_t>(m.n)), e(static_cast<std::size_t>(m.n));
  bool have = CVodeGetErrWeights(m.mem, m.work) == CV_SUCCESS;
  if (have) std::copy(N_VGetArrayPointer(m.work), N_VGetArrayPointer(m.work) + m.n, w.begin());
  have = have && CVodeGetEstLocalErrors(m.mem, m.work) == CV_SUCCESS;
  if (have) {
    std::copy(N_VGetArrayPointer(m.work), N_VGetArrayPointer(m.work) + m.n, e.begin());
    std::vector<int> idx(static_cast<std::size_t>(m.n));
    std::iota(idx.begin(), idx.end(), 0);
    auto score = [&](int i) {
      const double s = std::abs(e[i] * w[i]);
      return std::isfinite(s) ? s : std::numeric_limits<double>::max();
    };
    const int k = std::min(settings_.worst_states, m.n);
    std::partial_sort(idx.begin(), idx.begin() + k, idx.end(), [&](int a, int b) {
      const double sa = score(a), sb = score(b);
      return sa != sb ? sa > sb : a < b;
    });
    for (int j = 0; j < k; ++j) {
      const int i = idx[j];
      worst.push_back({i, names_[i], x_[i], score(i)});
    }
  }
  const std::string name = flag_name(flag);
  std::ostringstream os;
  os.precision(9);
  os << "time-domain solver failed at t = " << t_ << " s: " << call << " returned " << name;
  if (m.callback_error) {
    try {
      std::rethrow_exception(m.callback_error);
    } catch (const std::exception& ex) {
      os << " (the model threw: " << ex.what() << ")";
    } catch (...) {
      os << " (the model threw a non-standard exception)";
    }
  }
  if (!worst.empty()) {
    os << "; states with the largest weighted local error:";
    os.precision(6);
    for (std::size_t j = 0; j < worst.size(); ++j)
      os << (j ? ", " : " ") << worst[j].name << " = " << worst[j].value << " (error " << worst[j].weighted_error
         << ")";
  }
  throw SolverError(os.str(), name, t_, std::move(worst));
}

}  // namespace pdma::simulation
