#pragma once
// Internal to svm/: conjugate-gradient descent on the smoothed hinge of a ScaledProblem.
//
// The smoothed hinge h_mu(m) = max_{a in [0,1]} a (1 - m) - mu a^2 / 2 is 0 for m >= 1,
// (1 - m)^2 / (2 mu) on the band 1 - mu < m < 1 and 1 - m - mu/2 below it, so
// F_mu(theta) = 0.5 |v|^2 + c sum h_mu(z_i' theta) is convex, piecewise quadratic and C^1,
// and its gradient P theta - c Z' a (P = diag(1, .., 1, 0)) gives multipliers
// alpha = c a in [0, c]; scaling down the heavier class makes y' alpha = 0, a dual point.
#include <Eigen/Dense>

#include <vector>

#include "svm/scaled_problem.hpp"

namespace wam::svm::detail {

class SmoothedCg {
 public:
  explicit SmoothedCg(const ScaledProblem& pb);

  // Sets mu and the iterate; evaluates everything below at it.
  void start_stage(const Eigen::VectorXd& theta, double mu);
  // Polak-Ribiere+ CG with exact line searches until the smoothed duality gap
  // F_mu - D_mu is at most target, or max_steps; returns the steps taken.
  int run_stage(int max_steps, double target);

  const Eigen::VectorXd& theta() const { return theta_; }
  const Eigen::VectorXd& margins() const { return m_; }  // Z theta
  const std::vector<signed char>& zones();  // band membership of each point (Zone)
  double primal() const { return primal_; }  // the unsmoothed P(theta)
  double dual() const { return dual_; }      // D(alpha()), a lower bound on min P
  Eigen::VectorXd alpha() const;             // the feasible dual point behind dual()

 private:
  void evaluate();
  double derivative(double t, double tPp, double pPp, double& slope);
  double line_search();

  const ScaledProblem& pb_;
  const int N_, n_, d_;
  const Eigen::MatrixXd ZtZ_;
  double mu_ = 1.0, inv_mu_ = 1.0;
  Eigen::LDLT<Eigen::MatrixXd> precond_;
  Eigen::VectorXd theta_, m_, a_, s_, g_, h_, h_old_, p_, vpos_, vneg_;
  Eigen::ArrayXd r_, s2_;
  std::vector<signed char> zone_;
  double primal_ = 0.0, smoothed_ = 0.0, dual_ = 0.0, smoothed_dual_ = 0.0;
  double fpos_ = 1.0, fneg_ = 1.0;
};

}  // namespace wam::svm::detail
