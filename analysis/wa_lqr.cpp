#include "wamsep/wa_lqr.hpp"

#include <cmath>
#include <fmt/format.h>
#include <stdexcept>

#include "wamsep/error.hpp"

namespace wam::analysis {

void check_lqr_problem(const LqrProblem& problem) {
  const auto fail = [](const std::string& what) { return std::invalid_argument("LqrProblem: " + what); };
  const std::size_t L = problem.A.size();
  if (L == 0) throw fail("no blocks (A is empty)");
  if (problem.B.size() != L) throw fail(fmt::format("{} maps A but {} maps B", L, problem.B.size()));
  if (problem.Q.size() != L + 1) throw fail(fmt::format("{} maps A need {} weights Q (the last terminal), not {}", L, L + 1, problem.Q.size()));
  if (!(problem.r > 0) || !std::isfinite(problem.r)) throw fail(fmt::format("r = {} is not positive and finite", problem.r));
  const Eigen::Index d = problem.A.front().rows(), du = problem.B.front().cols();
  if (d == 0 || du == 0) throw fail("empty state or control");
  for (std::size_t l = 0; l < L; ++l) {
    if (problem.A[l].rows() != d || problem.A[l].cols() != d) throw fail(fmt::format("A[{}] is not {} x {}", l, d, d));
    if (problem.B[l].rows() != d || problem.B[l].cols() != du) throw fail(fmt::format("B[{}] is not {} x {}", l, d, du));
  }
  for (std::size_t l = 0; l <= L; ++l)
    if (problem.Q[l].rows() != d || problem.Q[l].cols() != d) throw fail(fmt::format("Q[{}] is not {} x {}", l, d, d));
  for (std::size_t l = 0; l < L; ++l)
    if (!problem.A[l].allFinite() || !problem.B[l].allFinite()) throw fail(fmt::format("A[{}] or B[{}] holds a value that is not finite", l, l));
  for (std::size_t l = 0; l <= L; ++l)
    if (!problem.Q[l].allFinite()) throw fail(fmt::format("Q[{}] holds a value that is not finite", l));
}

LqrNotFinite::LqrNotFinite(std::size_t stage_index, std::string what)
    : std::runtime_error(fmt::format("solve_lqr: {}_{} is not finite", what, stage_index)), stage(stage_index), quantity(std::move(what)) {}

LqrSolution solve_lqr(const LqrProblem& problem) {
  check_lqr_problem(problem);
  const std::size_t L = problem.A.size();
  LqrSolution solution;
  solution.K.resize(L);
  solution.P.resize(L + 1);
  solution.P[L] = 0.5 * (problem.Q[L] + problem.Q[L].transpose());
  if (!solution.P[L].allFinite()) throw LqrNotFinite(L, "P");
  for (std::size_t l = L; l-- > 0;) {
    const Eigen::MatrixXd& A = problem.A[l];
    const Eigen::MatrixXd& B = problem.B[l];
    const Eigen::MatrixXd& next = solution.P[l + 1];
    const Eigen::MatrixXd PB = next * B;
    Eigen::MatrixXd S = B.transpose() * PB;
    S.diagonal().array() += problem.r;
    // S >= r I is symmetric positive definite: its Cholesky factor always exists.
    solution.K[l] = Eigen::LLT<Eigen::MatrixXd>(0.5 * (S + S.transpose())).solve(PB.transpose() * A);
    if (!solution.K[l].allFinite()) throw LqrNotFinite(l, "K");
    const Eigen::MatrixXd closed = A - B * solution.K[l];
    Eigen::MatrixXd P = problem.Q[l] + problem.r * solution.K[l].transpose() * solution.K[l] + closed.transpose() * next * closed;
    solution.P[l] = 0.5 * (P + P.transpose());
    if (!solution.P[l].allFinite()) throw LqrNotFinite(l, "P");
  }
  return solution;
}

double lqr_cost(const LqrSolution& solution, const Eigen::VectorXd& x0) { return x0.dot(solution.P.front() * x0); }

double spectral_radius(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& K) {
  const Eigen::MatrixXd closed = A - B * K;
  return Eigen::EigenSolver<Eigen::MatrixXd>(closed, false).eigenvalues().cwiseAbs().maxCoeff();
}

void check_penalty_schedule(const ControlPenaltySchedule& schedule) {
  // The comparisons are written so that NaN fails them.
  if (!(schedule.r_init >= kMinControlPenalty && schedule.r_init <= kMaxControlPenalty))
    throw ParameterError(Parameter::lqr_r_init, fmt::format("{} is not a control penalty in [{:g}, {:g}] (where the Riccati "
                                                            "arithmetic is exact)", schedule.r_init, kMinControlPenalty, kMaxControlPenalty));
  if (!(schedule.r_final >= schedule.r_init && schedule.r_final <= kMaxControlPenalty))
    throw ParameterError(Parameter::lqr_r_final, fmt::format("{} is not a penalty at or above the initial one ({}) and at most {:g}",
                                                             schedule.r_final, schedule.r_init, kMaxControlPenalty));
  if (!(schedule.tau_r >= kMinPenaltyChunks && schedule.tau_r <= kMaxPenaltyChunks))
    throw ParameterError(Parameter::lqr_tau_r, fmt::format("{} is not a number of chunks in [{:g}, {:g}]", schedule.tau_r,
                                                           kMinPenaltyChunks, kMaxPenaltyChunks));
  if (schedule.chunks < 1 || schedule.chunks > kMaxChunks)
    throw ParameterError(Parameter::lqr_chunks, fmt::format("{} is not a number of action chunks from 1 to {}", schedule.chunks, kMaxChunks));
}

double control_penalty(const ControlPenaltySchedule& schedule, int tau) {
  return std::min(schedule.r_final, schedule.r_init * std::exp(static_cast<double>(tau) / schedule.tau_r));
}

std::vector<double> control_penalties(const ControlPenaltySchedule& schedule) {
  check_penalty_schedule(schedule);
  std::vector<double> penalties;
  for (int tau = 0; tau < schedule.chunks; ++tau) penalties.push_back(control_penalty(schedule, tau));
  return penalties;
}

}  // namespace wam::analysis
