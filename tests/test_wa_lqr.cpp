// WA-LQR's numerics (wamsep/wa_lqr.hpp): the Riccati gains and cost-to-go against the same LQR
// posed as one dense equality-constrained QP (its KKT system solved directly), the first gain of a
// long horizon against scipy's discrete algebraic Riccati solution (tests/reference/lqr_reference.py),
// the r(tau) schedule exactly.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "wamsep/error.hpp"
#include "analysis/wa_lqr_gains.hpp"
#include "wamsep/wa_lqr.hpp"

using wam::analysis::ControlPenaltySchedule;
using wam::analysis::LqrProblem;
using wam::analysis::LqrSolution;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

MatrixXd gaussian(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& random) {
  std::normal_distribution<double> normal;
  MatrixXd m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = normal(random);
  return m;
}

// A random map scaled to the given spectral radius (< 1 stable, > 1 unstable).
MatrixXd with_spectral_radius(Eigen::Index d, double radius, std::mt19937_64& random) {
  const MatrixXd m = gaussian(d, d, random);
  return m * (radius / Eigen::EigenSolver<MatrixXd>(m, false).eigenvalues().cwiseAbs().maxCoeff());
}

// W W' / d with W d x rank: positive definite (almost surely) at rank d, semi-definite below.
MatrixXd random_weight(Eigen::Index d, Eigen::Index rank, std::mt19937_64& random) {
  const MatrixXd w = gaussian(d, rank, random);
  return w * w.transpose() / static_cast<double>(d);
}

LqrProblem random_problem(Eigen::Index d, Eigen::Index du, int L, double radius, bool identity_b, std::mt19937_64& random) {
  LqrProblem problem;
  for (int l = 0; l < L; ++l) {
    problem.A.push_back(with_spectral_radius(d, radius, random));
    problem.B.push_back(identity_b ? MatrixXd::Identity(d, d) : gaussian(d, du, random));
  }
  for (int l = 0; l <= L; ++l) problem.Q.push_back(random_weight(d, l % 2 == 0 ? d : std::max<Eigen::Index>(1, d / 2), random));
  problem.r = 0.3;
  return problem;
}

// The tail of the problem from block s as one QP over w = (x_s, ..., x_L, u_s, ..., u_{L-1}):
// min w' H w subject to x_s = x0 and x_{k+1} - A_k x_k - B_k u_k = 0, by its KKT system
// [2H C'; C 0] [w; nu] = [0; b], one right-hand side per unit x0. Returns W (w = W x0).
struct DenseQp {
  MatrixXd H, W;
  Eigen::Index d = 0, du = 0, states = 0;
};

DenseQp solve_dense_qp(const LqrProblem& problem, int s) {
  const int L = static_cast<int>(problem.A.size()), n = L - s;
  const Eigen::Index d = problem.A.front().rows(), du = problem.B.front().cols();
  const Eigen::Index states = (n + 1) * d, vars = states + n * du, cons = (n + 1) * d;
  DenseQp qp{MatrixXd::Zero(vars, vars), {}, d, du, states};
  for (int k = 0; k <= n; ++k) qp.H.block(k * d, k * d, d, d) = problem.Q[s + k];
  for (int k = 0; k < n; ++k) qp.H.block(states + k * du, states + k * du, du, du) = problem.r * MatrixXd::Identity(du, du);
  MatrixXd C = MatrixXd::Zero(cons, vars);
  C.block(0, 0, d, d) = MatrixXd::Identity(d, d);
  for (int k = 0; k < n; ++k) {
    C.block((k + 1) * d, (k + 1) * d, d, d) = MatrixXd::Identity(d, d);
    C.block((k + 1) * d, k * d, d, d) = -problem.A[s + k];
    C.block((k + 1) * d, states + k * du, d, du) = -problem.B[s + k];
  }
  MatrixXd kkt = MatrixXd::Zero(vars + cons, vars + cons);
  kkt.topLeftCorner(vars, vars) = 2.0 * qp.H;
  kkt.topRightCorner(vars, cons) = C.transpose();
  kkt.bottomLeftCorner(cons, vars) = C;
  MatrixXd rhs = MatrixXd::Zero(vars + cons, d);
  rhs.block(vars, 0, d, d) = MatrixXd::Identity(d, d);
  qp.W = kkt.fullPivLu().solve(rhs).topRows(vars);
  return qp;
}

double relative(const MatrixXd& got, const MatrixXd& want) { return (got - want).norm() / std::max(want.norm(), 1e-300); }

}  // namespace

TEST_CASE("wa_lqr: Riccati gains and cost-to-go equal the dense KKT solution of the same QP", "[wa_lqr]") {
  std::mt19937_64 random(17);
  int cases = 0;
  for (const double radius : {0.5, 0.95, 1.3, 2.0}) {
    for (const Eigen::Index d : {1, 3, 8}) {
      for (const int L : {1, 4, 12}) {
        for (const bool identity_b : {true, false}) {
          const Eigen::Index du = identity_b ? d : std::max<Eigen::Index>(1, d - 1);
          const LqrProblem problem = random_problem(d, du, L, radius, identity_b, random);
          const LqrSolution solution = wam::analysis::solve_lqr(problem);
          REQUIRE(solution.K.size() == static_cast<std::size_t>(L));
          REQUIRE(solution.P.size() == static_cast<std::size_t>(L + 1));
          INFO("radius " << radius << ", d_z " << d << ", d_u " << du << ", L " << L);
          CHECK(relative(solution.P[L], problem.Q[L]) == 0.0);
          for (int s = 0; s < L; ++s) {
            INFO("from block " << s);
            const DenseQp qp = solve_dense_qp(problem, s);
            // The first control of the QP is -K_s x_s; its optimal cost matrix is W' H W = P_s.
            const MatrixXd K = -qp.W.block(qp.states, 0, du, d);
            const MatrixXd P = qp.W.transpose() * qp.H * qp.W;
            CHECK(relative(solution.K[s], K) < 1e-9);
            CHECK(relative(solution.P[s], P) < 1e-9);
          }
          // Total cost from a random x0: the Riccati value, the QP's and the closed-loop rollout's.
          const VectorXd x0 = gaussian(d, 1, random);
          const DenseQp qp = solve_dense_qp(problem, 0);
          const VectorXd w = qp.W * x0;
          const double qp_cost = w.dot(qp.H * w);
          double rollout = 0.0;
          VectorXd x = x0;
          for (int l = 0; l < L; ++l) {
            const VectorXd u = -solution.K[l] * x;
            rollout += x.dot(problem.Q[l] * x) + problem.r * u.squaredNorm();
            x = problem.A[l] * x + problem.B[l] * u;
          }
          rollout += x.dot(problem.Q[L] * x);
          const double cost = wam::analysis::lqr_cost(solution, x0);
          CHECK(std::abs(cost - qp_cost) <= 1e-9 * qp_cost);
          CHECK(std::abs(rollout - qp_cost) <= 1e-9 * qp_cost);
          ++cases;
        }
      }
    }
  }
  CHECK(cases == 72);
}

TEST_CASE("wa_lqr: closed-loop spectral radius of A - B K", "[wa_lqr]") {
  MatrixXd A(2, 2), B = MatrixXd::Identity(2, 2), K(2, 2);
  A << 1.5, 1.0, 0.0, 0.5;
  K << 0.5, 0.0, 0.0, 0.0;
  // A - K = [[1, 1], [0, 0.5]]: eigenvalues 1 and 0.5.
  CHECK(wam::analysis::spectral_radius(A, B, K) == Approx(1.0).epsilon(1e-14));
  MatrixXd rotation(2, 2);
  rotation << 0.0, -0.8, 0.8, 0.0;  // eigenvalues +-0.8i
  CHECK(wam::analysis::spectral_radius(rotation, B, MatrixXd::Zero(2, 2)) == Approx(0.8).epsilon(1e-14));
}

TEST_CASE("wa_lqr: a long horizon's first gain converges to scipy's discrete algebraic Riccati solution", "[wa_lqr][reference]") {
  std::mt19937_64 random(5);
  const std::string dir = std::string(WAM_BINARY_DIR) + "/scratch";
  std::filesystem::create_directories(dir);
  for (const double radius : {0.7, 1.4}) {
    const Eigen::Index d = 6, du = 3;
    const MatrixXd A = with_spectral_radius(d, radius, random), B = gaussian(d, du, random), Q = random_weight(d, d, random);
    const double r = 0.5;
    const std::string problem_file = dir + "/lqr_dare_problem.txt", answer_file = dir + "/lqr_dare_answer.txt";
    {
      std::ofstream out(problem_file);
      out.precision(17);
      out << d << ' ' << du << ' ' << r << '\n' << A << '\n' << B << '\n' << Q << '\n';
    }
    const std::string command = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/lqr_reference.py dare " +
                                problem_file + " " + answer_file;
    REQUIRE(std::system(command.c_str()) == 0);
    std::ifstream in(answer_file);
    MatrixXd K_dare(du, d), P_dare(d, d);
    for (Eigen::Index i = 0; i < K_dare.size(); ++i) in >> K_dare(i / d, i % d);
    for (Eigen::Index i = 0; i < P_dare.size(); ++i) in >> P_dare(i / d, i % d);
    REQUIRE(in.good());

    const int L = 400;
    LqrProblem problem{std::vector<MatrixXd>(L, A), std::vector<MatrixXd>(L, B), std::vector<MatrixXd>(L + 1, Q), r};
    const LqrSolution solution = wam::analysis::solve_lqr(problem);
    INFO("radius " << radius);
    CHECK(relative(solution.K.front(), K_dare) < 1e-6);
    CHECK(relative(solution.P.front(), P_dare) < 1e-6);
    CHECK(wam::analysis::spectral_radius(A, B, solution.K.front()) < 1.0);  // the infinite-horizon gain stabilises
  }
}

TEST_CASE("wa_lqr: the control penalty schedule and its saturation are exact", "[wa_lqr][reference]") {
  const ControlPenaltySchedule schedule{.r_init = 0.5, .r_final = 3.0, .tau_r = 2.0, .chunks = 8};
  const auto penalties = wam::analysis::control_penalties(schedule);
  REQUIRE(penalties.size() == 8);
  // r(tau) = min(R_final, R_init exp(tau / tau_R)): R_init exp(tau / 2) passes 3 between tau = 3 and 4.
  for (int tau = 0; tau < 4; ++tau) CHECK(penalties[tau] == 0.5 * std::exp(tau / 2.0));
  for (int tau = 4; tau < 8; ++tau) CHECK(penalties[tau] == 3.0);
  CHECK(penalties[0] == 0.5);

  // The same schedule from Python's math.exp, printed with repr: equal to the last bit.
  const std::string dir = std::string(WAM_BINARY_DIR) + "/scratch";
  std::filesystem::create_directories(dir);
  const std::string answer = dir + "/lqr_schedule_answer.txt";
  const std::string command = std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR +
                              "/tests/reference/lqr_reference.py schedule 0.001 1000 1.7 40 " + answer;
  REQUIRE(std::system(command.c_str()) == 0);
  std::ifstream in(answer);
  const auto wide = wam::analysis::control_penalties({.r_init = 0.001, .r_final = 1000, .tau_r = 1.7, .chunks = 40});
  int saturated = 0;
  for (int tau = 0; tau < 40; ++tau) {
    std::string text;
    in >> text;
    REQUIRE(!text.empty());
    INFO("tau " << tau << ": python " << text);
    CHECK(wide[tau] == std::strtod(text.c_str(), nullptr));
    saturated += wide[tau] == 1000.0;
  }
  CHECK(saturated == 40 - 24);  // 0.001 exp(tau / 1.7) < 1000 for tau < 1.7 ln(1e6) = 23.49
}

TEST_CASE("wa_lqr: bad schedules and problems are refused naming the field", "[wa_lqr]") {
  using wam::Parameter;
  const auto refuses = [](ControlPenaltySchedule schedule, Parameter parameter) {
    try {
      wam::analysis::check_penalty_schedule(schedule);
      FAIL("accepted");
    } catch (const wam::ParameterError& error) {
      CHECK(error.parameter() == parameter);
    }
  };
  refuses({.r_init = 0.0}, Parameter::lqr_r_init);
  refuses({.r_init = std::nan("")}, Parameter::lqr_r_init);
  refuses({.r_init = 2.0, .r_final = 1.0}, Parameter::lqr_r_final);
  refuses({.r_final = INFINITY}, Parameter::lqr_r_final);
  refuses({.tau_r = -1.0}, Parameter::lqr_tau_r);
  refuses({.chunks = 0}, Parameter::lqr_chunks);
  CHECK_NOTHROW(wam::analysis::check_penalty_schedule({.r_init = 1.0, .r_final = 1.0}));

  std::mt19937_64 random(1);
  LqrProblem problem = random_problem(3, 3, 2, 0.5, true, random);
  problem.Q.pop_back();
  CHECK_THROWS_AS(wam::analysis::solve_lqr(problem), std::invalid_argument);
  problem = random_problem(3, 3, 2, 0.5, true, random);
  problem.r = 0.0;
  CHECK_THROWS_AS(wam::analysis::solve_lqr(problem), std::invalid_argument);
  problem = random_problem(3, 3, 2, 0.5, true, random);
  problem.B[1] = MatrixXd::Identity(3, 2);
  CHECK_THROWS_AS(wam::analysis::solve_lqr(problem), std::invalid_argument);
}

TEST_CASE("wa_lqr: a library caller's bad WA-LQR options are a ParameterError naming the field", "[wa_lqr][walqr_options]") {
  using wam::Parameter;
  using wam::analysis::WaLqrOptions;
  // Two stages, one timestep, d_z = 2, in memory (no file): what compute_wa_lqr_gains needs.
  wam::analysis::LatentDynamics dynamics;
  dynamics.path = "memory";
  dynamics.layers = {0, 1};
  dynamics.timesteps = {0.5};
  dynamics.dz = dynamics.du = 2;
  dynamics.A = {{0.5 * MatrixXd::Identity(2, 2)}};
  std::vector<std::vector<wam::analysis::StageBasis>> bases(1, std::vector<wam::analysis::StageBasis>(2));
  for (auto& basis : bases[0]) {
    basis.vz = VectorXd::Unit(2, 0);
    basis.ez_norm = 1.0;
  }
  // The options with one change from the defaults.
  const auto with = [](auto change) {
    WaLqrOptions options;
    change(options);
    return options;
  };
  const auto refuses = [&](const WaLqrOptions& options, Parameter parameter, const std::string& what) {
    for (int call = 0; call < 2; ++call) {
      try {
        if (call == 0) wam::analysis::check_wa_lqr_options(options);
        else wam::analysis::compute_wa_lqr_gains(dynamics, bases, options);
        FAIL("accepted");
      } catch (const wam::ParameterError& error) {
        CHECK(error.parameter() == parameter);
        CHECK(std::string(error.what()) == what);
      }
    }
  };
  refuses(with([](WaLqrOptions& o) { o.q = -1.0; }), Parameter::lqr_q,
          "WaLqrOptions::q: -1 is not a number in [0, 1e+12] (where the Riccati arithmetic is exact)");
  refuses(with([](WaLqrOptions& o) { o.q_feature = std::nan(""); }), Parameter::lqr_q_feature,
          "WaLqrOptions::q_feature: nan is not a number in [0, 1e+12] (where the Riccati arithmetic is exact)");
  refuses(with([](WaLqrOptions& o) { o.q_terminal = 1e13; }), Parameter::lqr_q_terminal,
          "WaLqrOptions::q_terminal: 10000000000000 is not a number in [0, 1e+12] (where the Riccati arithmetic is exact)");
  refuses(with([](WaLqrOptions& o) { o.lambda = -INFINITY; }), Parameter::lqr_lambda,
          "WaLqrOptions::lambda: -inf is not a number in [-1e+12, 1e+12] (where the setpoint's arithmetic is exact)");
  refuses(with([](WaLqrOptions& o) { o.schedule.chunks = 0; }), Parameter::lqr_chunks,
          "ControlPenaltySchedule::chunks: 0 is not a number of action chunks from 1 to 100000");
  refuses(with([](WaLqrOptions& o) { o.setpoint = static_cast<wam::analysis::Setpoint>(7); }), Parameter::lqr_setpoint,
          "WaLqrOptions::setpoint: 7 is not Setpoint::absolute or Setpoint::nominal");
  refuses(with([](WaLqrOptions& o) { o.control = static_cast<wam::analysis::ControlMap>(-1); }), Parameter::lqr_control,
          "WaLqrOptions::control: -1 is not ControlMap::subspace or ControlMap::dynamics");
  CHECK_THROWS_AS(wam::analysis::parse_setpoint("relative"), wam::ParameterError);
  CHECK(wam::analysis::parse_control_map("dynamics") == wam::analysis::ControlMap::dynamics);

  // The bounds themselves are accepted, and the gains come back flat with their dimensions.
  CHECK_NOTHROW(wam::analysis::check_wa_lqr_options(with([](WaLqrOptions& o) {
    o.q = 0.0;
    o.q_feature = o.q_terminal = 1e12;
    o.lambda = -1e12;
  })));
  const auto gains = wam::analysis::compute_wa_lqr_gains(dynamics, bases, with([](WaLqrOptions& o) { o.schedule.chunks = 3; }));
  CHECK((gains.T == 1 && gains.H == 3 && gains.L == 1 && gains.du == 2 && gains.dz == 2));
  CHECK(gains.K.size() == 1 * 3 * 1 * 2 * 2);
  CHECK(gains.gain_norm.size() == 3);
  CHECK(gains.beta_target == std::vector<double>{1.0, 1.0});
  for (double k : gains.K) CHECK(std::isfinite(k));
}
