#pragma once
// The numerics of WA-LQR (SPEC "Steering control", paper Sec. 4.2, Eq. wamlqr_per_timestep_problem):
// a finite-horizon, time-varying LQR over the L blocks of one denoising pass,
//   min  sum_{l<L} (x_l' Q_l x_l + u_l' r I u_l) + x_L' Q_L x_L   s.t.  x_{l+1} = A_l x_l + B_l u_l,
// solved by backward Riccati recursion in O(L d^3); the control penalty schedule over action
// chunks r(tau) = min(R_final, R_init exp(tau / tau_R)); the closed-loop maps' spectral radii.
#include <Eigen/Dense>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace wam::analysis {

// One L-step problem. A: L maps d_z x d_z; B: L maps d_z x d_u (all the same d_u); Q: L + 1
// symmetric positive semi-definite d_z x d_z weights, Q[L] the terminal one; r > 0.
struct LqrProblem {
  std::vector<Eigen::MatrixXd> A, B, Q;
  double r = 1.0;
};

struct LqrSolution {
  std::vector<Eigen::MatrixXd> K;  // L gains, d_u x d_z: u_l = -K_l x_l is optimal
  std::vector<Eigen::MatrixXd> P;  // L + 1 cost-to-go matrices: the optimal cost from x_l is x_l' P_l x_l; P_L = Q_L
};

// Throws std::invalid_argument when the shapes do not fit, r is not positive and finite, or a map
// or weight holds a value that is not finite.
void check_lqr_problem(const LqrProblem& problem);

// A Riccati quantity of one stage that is not finite: the problem's scale (maps that grow over
// the horizon, huge weights) overflows double. stage: l of K_l or P_l; quantity: "P" or "K".
struct LqrNotFinite : std::runtime_error {
  LqrNotFinite(std::size_t stage, std::string quantity);
  std::size_t stage;
  std::string quantity;
};

// Backward Riccati recursion: S_l = r I + B_l' P_{l+1} B_l, K_l = S_l^{-1} B_l' P_{l+1} A_l and
// P_l = Q_l + r K_l' K_l + (A_l - B_l K_l)' P_{l+1} (A_l - B_l K_l) (the Joseph form, which keeps P_l
// symmetric positive semi-definite in floating point), symmetrised at each step. Throws
// LqrNotFinite at the first stage (from the last) whose K_l or P_l is not finite.
LqrSolution solve_lqr(const LqrProblem& problem);

// The optimal cost from x_0: x_0' P_0 x_0.
double lqr_cost(const LqrSolution& solution, const Eigen::VectorXd& x0);

// Largest |eigenvalue| of the closed-loop map A - B K.
double spectral_radius(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& K);

// r(tau) = min(R_final, R_init exp(tau / tau_R)) for the action chunks tau = 0 .. H_a - 1.
struct ControlPenaltySchedule {
  double r_init = 1.0;
  double r_final = 1e6;
  double tau_r = 1.0;
  int chunks = 1;  // H_a
};

// Throws ParameterError (wamsep/error.hpp) naming the first field out of range: r_init in
// [kMinControlPenalty, kMaxControlPenalty], r_final in [r_init, kMaxControlPenalty], tau_r in
// [kMinPenaltyChunks, kMaxPenaltyChunks], chunks 1 to kMaxChunks. Inside them S = r I + B'PB and
// its solve stay well inside double's range for weights and maps of the bounds below.
inline constexpr int kMaxChunks = 100000;
inline constexpr double kMinControlPenalty = 1e-12, kMaxControlPenalty = 1e12;
inline constexpr double kMinPenaltyChunks = 1e-12, kMaxPenaltyChunks = 1e12;

// The bounds `lqr` holds its other inputs to (README.md, "lqr"), where one Riccati stage's
// products (|A|^2 |P|, q_terminal (q + q_feature)) stay below 1e250: q, q_feature and q_terminal
// in [0, kMaxStateWeight]; |lambda| <= kMaxSetpointStrength; every value of A~, B~ at most
// kMaxMapValue in magnitude; z_nominal's and |e^z| at most kMaxLatentValue. Over many stages the
// recursion can still overflow (rho(A~)^(2L)): LqrNotFinite says where.
inline constexpr double kMaxStateWeight = 1e12;
inline constexpr double kMaxSetpointStrength = 1e12;
inline constexpr double kMaxMapValue = 1e50;
inline constexpr double kMaxLatentValue = 1e100;
void check_penalty_schedule(const ControlPenaltySchedule& schedule);
double control_penalty(const ControlPenaltySchedule& schedule, int tau);
std::vector<double> control_penalties(const ControlPenaltySchedule& schedule);

}  // namespace wam::analysis
