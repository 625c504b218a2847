#pragma once
// The solvers bench_mpc compares, behind one interface, each on a TubeMpcProblem whose measured
// error is set and from a guess z improved in place: the Gauss-Newton SQP (real-time iteration
// or to convergence; Riccati or dense QP, controllers/numerics/gauss_newton_rti.h), NLopt SLSQP
// configured as controllers/rmpc_controller.cc configures it, and (built with IPOPT) IPOPT with
// the exact Hessian of the Lagrangian and a primal-dual warm start from its previous solution.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlopt.hpp>

#include "controllers/numerics/gauss_newton_rti.h"
#include "controllers/numerics/tube_mpc_problem.h"

#ifdef WMRLAB_HAVE_IPOPT
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wnon-virtual-dtor"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Woverloaded-virtual"
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#pragma GCC diagnostic pop
#endif

namespace wmrlab::bench {

// The stopping tolerances every solver gets: relative 1e-6 on the cost and step (rmpc's
// `tolerance`), constraints held to a tenth of rmpc's acceptance 1e-6.
constexpr double kRelativeTolerance = 1e-6;
constexpr double kConstraintMargin = 1e-7;

class BenchSolver {
 public:
  virtual ~BenchSolver() = default;
  virtual std::string name() const = 0;
  // Improves z in place; false when the solver itself reports a failure.
  virtual bool Solve(TubeMpcProblem& problem, std::vector<double>& z) = 0;
  // Forget warm-start state (a new run, or after a failed tick).
  virtual void Restart() {}
  virtual double iterations() const = 0;  // of the last Solve
};

class GaussNewtonSolver final : public BenchSolver {
 public:
  GaussNewtonSolver(std::string name, const TubeMpcProblem& problem, int max_iterations, GaussNewtonQp qp)
      : name_(std::move(name)), rti_(problem) {
    options_.max_iterations = max_iterations;
    options_.step_tolerance = kRelativeTolerance;
    options_.qp = qp;
  }
  std::string name() const override { return name_; }
  bool Solve(TubeMpcProblem& problem, std::vector<double>& z) override {
    return static_cast<int>(rti_.Solve(problem, z.data(), options_)) > 0;
  }
  double iterations() const override { return rti_.iterations(); }

 private:
  std::string name_;
  GaussNewtonRti rti_;
  GaussNewtonOptions options_;
};

class SlsqpSolver final : public BenchSolver {
 public:
  explicit SlsqpSolver(TubeMpcProblem& problem)
      : problem_(&problem), optimizer_(nlopt::LD_SLSQP, static_cast<unsigned>(problem.variable_count())) {
    const auto n = static_cast<std::size_t>(problem.variable_count());
    std::vector<double> lower(n), upper(n);
    problem.Bounds(lower.data(), upper.data());
    optimizer_.set_lower_bounds(lower);
    optimizer_.set_upper_bounds(upper);
    optimizer_.set_min_objective(&SlsqpSolver::Objective, this);
    optimizer_.add_inequality_mconstraint(&SlsqpSolver::Constraints, this,
                                          std::vector<double>(static_cast<std::size_t>(problem.constraint_count()),
                                                              kConstraintMargin));
    optimizer_.set_maxeval(100);
    optimizer_.set_ftol_rel(kRelativeTolerance);
    optimizer_.set_xtol_rel(kRelativeTolerance);
  }
  std::string name() const override { return "slsqp"; }
  bool Solve(TubeMpcProblem& problem, std::vector<double>& z) override {
    problem_ = &problem;
    double cost = 0;
    try {
      return optimizer_.optimize(z, cost) > 0;
    } catch (const std::exception&) {
      return false;
    }
  }
  double iterations() const override { return optimizer_.get_numevals(); }

 private:
  static double Objective(unsigned, const double* z, double* gradient, void* data) {
    return static_cast<SlsqpSolver*>(data)->problem_->Objective(z, gradient);
  }
  static void Constraints(unsigned, double* values, unsigned, const double* z, double* jacobian, void* data) {
    static_cast<SlsqpSolver*>(data)->problem_->Constraints(z, values, jacobian);
  }
  TubeMpcProblem* problem_;
  nlopt::opt optimizer_;
};

#ifdef WMRLAB_HAVE_IPOPT
// The Lagrangian L = σ J(z) + Σ μ_f c_f(z): the input tube is linear, so its Hessian is that of
// σ Σ_i ℓ_i(e_i, u_i) + φ(e_N) with φ = σ (terminal cost) + Σ_f μ_f C_fᵀ e_N, assembled as an
// optimal-control Hessian: Σ_i D_iᵀ W_i D_i + D_Nᵀ ∇²φ D_N, D_i = ∂(e_i, u_i)/∂z, W_i =
// σ ∇²ℓ_i + Σ_k λ_{i+1,k} ∇² f_{i,k} with the costates λ of the adjoint pass. ∇²φ is exact (the
// terminal residuals are linear); W_i is the central difference of the analytic stage gradient
// σ ∇ℓ_i + [A_iᵀ λ_{i+1}; B_iᵀ λ_{i+1}] (step 1e-5: error ~1e-10 relative, below IPOPT's tol).
class TubeMpcNlp final : public Ipopt::TNLP {
 public:
  struct WarmStart {
    std::vector<double> z_lower, z_upper, lambda;
    bool valid = false;
  };
  TubeMpcNlp(TubeMpcProblem& problem, const std::vector<double>& guess, const WarmStart& warm)
      : problem_(problem), guess_(guess), warm_(warm), probe_(ProbeSettings(problem.settings())) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = problem_.variable_count();
    m = problem_.constraint_count();
    nnz_jac_g = n * m;
    nnz_h_lag = n * (n + 1) / 2;
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m, Ipopt::Number* g_l,
                       Ipopt::Number* g_u) override {
    problem_.Bounds(x_l, x_u);
    for (Ipopt::Index i = 0; i < n; ++i) {
      x_l[i] = std::max(x_l[i], -1e19);
      x_u[i] = std::min(x_u[i], 1e19);
    }
    for (Ipopt::Index i = 0; i < m; ++i) {
      g_l[i] = -1e19;
      g_u[i] = 0.0;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* z_L,
                          Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda, Ipopt::Number* lambda) override {
    if (init_x) std::copy(guess_.begin(), guess_.begin() + n, x);
    if (init_z) {
      if (!warm_.valid) return false;
      std::copy(warm_.z_lower.begin(), warm_.z_lower.begin() + n, z_L);
      std::copy(warm_.z_upper.begin(), warm_.z_upper.begin() + n, z_U);
    }
    if (init_lambda) {
      if (!warm_.valid) return false;
      std::copy(warm_.lambda.begin(), warm_.lambda.begin() + m, lambda);
    }
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& obj_value) override {
    obj_value = problem_.Objective(x, nullptr);
    return std::isfinite(obj_value);
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* grad_f) override {
    problem_.Objective(x, grad_f);
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    problem_.Constraints(x, g, nullptr);
    return true;
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index, Ipopt::Index* iRow,
                  Ipopt::Index* jCol, Ipopt::Number* values) override {
    if (!values) {
      for (Ipopt::Index i = 0; i < m; ++i)
        for (Ipopt::Index j = 0; j < n; ++j) {
          iRow[i * n + j] = i;
          jCol[i * n + j] = j;
        }
      return true;
    }
    values_.resize(static_cast<std::size_t>(m));
    problem_.Constraints(x, values_.data(), values);
    return true;
  }
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number obj_factor, Ipopt::Index m,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* iRow, Ipopt::Index* jCol,
              Ipopt::Number* values) override {
    if (!values) {
      Ipopt::Index k = 0;
      for (Ipopt::Index i = 0; i < n; ++i)
        for (Ipopt::Index j = 0; j <= i; ++j) {
          iRow[k] = i;
          jCol[k] = j;
          ++k;
        }
      return true;
    }
    const auto start = std::chrono::steady_clock::now();
    LagrangianHessian(x, obj_factor, lambda, m);
    Ipopt::Index k = 0;
    for (Ipopt::Index i = 0; i < n; ++i)
      for (Ipopt::Index j = 0; j <= i; ++j) values[k++] = hessian_(i, j);
    hessian_us_ += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number* z_L,
                         const Ipopt::Number* z_U, Ipopt::Index m, const Ipopt::Number*, const Ipopt::Number* lambda,
                         Ipopt::Number obj_value, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    solution_.assign(x, x + n);
    z_lower_.assign(z_L, z_L + n);
    z_upper_.assign(z_U, z_U + n);
    lambda_.assign(lambda, lambda + m);
    cost_ = obj_value;
  }

  const std::vector<double>& solution() const { return solution_; }
  // The next tick's warm start: the duals shifted by one stage like the primal guess (the last
  // stage's repeated), the terminal set's kept.
  WarmStart ShiftedDuals() const {
    WarmStart warm;
    if (solution_.empty()) return warm;
    const int N = problem_.horizon();
    const int stage_rows = TubeMpcProblem::kStageConstraints;
    warm.z_lower = z_lower_;
    warm.z_upper = z_upper_;
    warm.lambda = lambda_;
    for (int i = 0; i + 1 < N; ++i) {
      for (int j = 0; j < 2; ++j) {
        warm.z_lower[static_cast<std::size_t>(2 * i + j)] = z_lower_[static_cast<std::size_t>(2 * i + 2 + j)];
        warm.z_upper[static_cast<std::size_t>(2 * i + j)] = z_upper_[static_cast<std::size_t>(2 * i + 2 + j)];
      }
      for (int f = 0; f < stage_rows; ++f)
        warm.lambda[static_cast<std::size_t>(stage_rows * i + f)] =
            lambda_[static_cast<std::size_t>(stage_rows * (i + 1) + f)];
    }
    warm.valid = true;
    return warm;
  }
  double hessian_us() const { return hessian_us_; }

 private:
  static TubeMpcSettings ProbeSettings(TubeMpcSettings settings) {
    settings.horizon = 1;
    return settings;
  }
  // σ ∇ℓ(e, u) + [Aᵀλ; Bᵀλ] of one stage, from the one-stage probe.
  Eigen::Matrix<double, 5, 1> StageGradient(const Eigen::Matrix<double, 5, 1>& point, double sigma,
                                            const Eigen::Vector3d& costate) {
    probe_.SetMeasuredError(point.head<3>(), problem_.reference_motion());
    const double u[2] = {point[3], point[4]};
    probe_.StageModels(u, &probe_stage_, probe_terminal_);
    Eigen::Matrix<double, 5, 1> gradient;
    gradient.head<3>() = 2.0 * sigma * probe_stage_.Je.transpose() * probe_stage_.r + probe_stage_.A.transpose() * costate;
    gradient.tail<2>() = 2.0 * sigma * probe_stage_.Ju.transpose() * probe_stage_.r + probe_stage_.B.transpose() * costate;
    return gradient;
  }
  void LagrangianHessian(const double* x, double sigma, const double* lambda, Ipopt::Index m) {
    const int N = problem_.horizon();
    const int n = problem_.variable_count();
    stages_.resize(static_cast<std::size_t>(N));
    problem_.StageModels(x, stages_.data(), terminal_);
    // Costates: λ_N = ∇φ(e_N), λ_i = σ ∇_e ℓ_i + A_iᵀ λ_{i+1}.
    Eigen::Vector3d costate = 2.0 * sigma * terminal_.Je.transpose() * terminal_.r;
    const int terminal_rows = m - TubeMpcProblem::kStageConstraints * N;
    for (int f = 0; f < terminal_rows; ++f)
      costate += lambda[TubeMpcProblem::kStageConstraints * N + f] * problem_.TerminalFaceNormal(f);
    costates_.resize(static_cast<std::size_t>(N + 1));
    costates_[static_cast<std::size_t>(N)] = costate;
    for (int i = N - 1; i >= 0; --i) {
      const auto k = static_cast<std::size_t>(i);
      costates_[k] = 2.0 * sigma * stages_[k].Je.transpose() * stages_[k].r + stages_[k].A.transpose() * costates_[k + 1];
    }
    // Sensitivities D_i and the sum.
    hessian_.setZero(n, n);
    Eigen::MatrixXd sensitivity = Eigen::MatrixXd::Zero(3, n), D(5, n);
    for (int i = 0; i < N; ++i) {
      const auto k = static_cast<std::size_t>(i);
      Eigen::Matrix<double, 5, 1> point;
      point.head<3>() = problem_.PredictedError(i);
      point[3] = x[2 * i];
      point[4] = x[2 * i + 1];
      Eigen::Matrix<double, 5, 5> W;
      for (int j = 0; j < 5; ++j) {
        const double h = 1e-5 * (1.0 + std::fabs(point[j]));
        Eigen::Matrix<double, 5, 1> plus = point, minus = point;
        plus[j] += h;
        minus[j] -= h;
        W.col(j) = (StageGradient(plus, sigma, costates_[k + 1]) - StageGradient(minus, sigma, costates_[k + 1])) / (2 * h);
      }
      W = (0.5 * (W + W.transpose())).eval();
      D.setZero();
      D.topRows(3) = sensitivity;
      D(3, 2 * i) = 1.0;
      D(4, 2 * i + 1) = 1.0;
      hessian_.noalias() += D.transpose() * W * D;
      sensitivity = (stages_[k].A * sensitivity).eval();
      sensitivity.middleCols(2 * i, 2) += stages_[k].B;
    }
    hessian_.noalias() += sigma * 2.0 * sensitivity.transpose() * terminal_.Je.transpose() * terminal_.Je * sensitivity;
  }

  TubeMpcProblem& problem_;
  const std::vector<double>& guess_;
  const WarmStart& warm_;
  TubeMpcProblem probe_;
  TubeMpcProblem::StageModel probe_stage_;
  TubeMpcProblem::TerminalModel probe_terminal_;
  std::vector<TubeMpcProblem::StageModel> stages_;
  TubeMpcProblem::TerminalModel terminal_;
  std::vector<Eigen::Vector3d> costates_;
  Eigen::MatrixXd hessian_;
  std::vector<double> values_, solution_, z_lower_, z_upper_, lambda_;
  double cost_ = 0;
  double hessian_us_ = 0;
  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;
};

class IpoptSolver final : public BenchSolver {
 public:
  IpoptSolver() : app_(IpoptApplicationFactory()) {
    app_->Options()->SetIntegerValue("print_level", 0);
    app_->Options()->SetStringValue("sb", "yes");
    app_->Options()->SetStringValue("hessian_approximation", "exact");
    // IPOPT's tol is absolute on the scaled KKT error; near the reference the costs are ~1e-7,
    // so 1e-6 would stop at the first iterate: 1e-10 makes it as tight as the others' relative 1e-6.
    app_->Options()->SetNumericValue("tol", 1e-10);
    app_->Options()->SetNumericValue("acceptable_tol", 1e-8);
    app_->Options()->SetNumericValue("constr_viol_tol", kConstraintMargin);
    app_->Options()->SetIntegerValue("max_iter", 500);
    ok_ = app_->Initialize() == Ipopt::Solve_Succeeded;
  }
  std::string name() const override { return "ipopt"; }
  void Restart() override { warm_.valid = false; }
  bool Solve(TubeMpcProblem& problem, std::vector<double>& z) override {
    if (!ok_) return false;
    // Primal-dual warm start from the previous solution (what a CasADi user sets up); the first
    // solve of a run starts cold.
    app_->Options()->SetStringValue("warm_start_init_point", warm_.valid ? "yes" : "no");
    app_->Options()->SetNumericValue("mu_init", warm_.valid ? 1e-6 : 0.1);
    app_->Options()->SetNumericValue("warm_start_bound_push", 1e-6);
    app_->Options()->SetNumericValue("warm_start_slack_bound_push", 1e-6);
    app_->Options()->SetNumericValue("warm_start_mult_bound_push", 1e-6);
    Ipopt::SmartPtr<TubeMpcNlp> nlp = new TubeMpcNlp(problem, z, warm_);
    const Ipopt::ApplicationReturnStatus status = app_->OptimizeTNLP(nlp);
    iterations_ = 0;
    if (Ipopt::SmartPtr<Ipopt::SolveStatistics> statistics = app_->Statistics(); Ipopt::IsValid(statistics))
      iterations_ = statistics->IterationCount();
    hessian_us_ += nlp->hessian_us();
    const bool solved = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
    if (!solved || nlp->solution().empty()) {
      warm_.valid = false;
      return false;
    }
    z = nlp->solution();
    warm_ = nlp->ShiftedDuals();
    return true;
  }
  double iterations() const override { return iterations_; }
  double hessian_us() const { return hessian_us_; }  // summed over every solve

 private:
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  TubeMpcNlp::WarmStart warm_;
  bool ok_ = false;
  double iterations_ = 0;
  double hessian_us_ = 0;
};
#endif

}  // namespace wmrlab::bench
