// Conjugate-gradient descent on the smoothed hinge (smoothed_cg.hpp).
#include "svm/smoothed_cg.hpp"

#include <algorithm>

#include "svm/line_search.hpp"

namespace wam::svm::detail {

SmoothedCg::SmoothedCg(const ScaledProblem& pb)
    : pb_(pb), N_(pb.N()), n_(pb.n()), d_(n_ - 1), ZtZ_(pb.Z.transpose() * pb.Z), m_(N_),
      a_(N_), s_(N_), g_(n_), h_(n_), h_old_(n_), p_(n_), vpos_(d_), vneg_(d_), r_(N_), s2_(N_),
      zone_(N_, kOutside) {}

const std::vector<signed char>& SmoothedCg::zones() {
  for (int i = 0; i < N_; ++i) {
    const double r = (1.0 - m_[i]) * inv_mu_;
    zone_[i] = r <= 0.0 ? kOutside : r >= 1.0 ? kInside : kOnMargin;
  }
  return zone_;
}

Eigen::VectorXd SmoothedCg::alpha() const {
  Eigen::VectorXd alpha = pb_.c * a_;
  alpha.head(pb_.positives) *= fpos_;
  alpha.tail(N_ - pb_.positives) *= fneg_;
  return alpha;
}

void SmoothedCg::start_stage(const Eigen::VectorXd& theta, double mu) {
  mu_ = mu;
  inv_mu_ = 1.0 / mu;
  // Preconditioner: a bound on the Hessian (every point on the band), which puts the bias
  // and the weights on the same footing whatever c / mu is.
  Eigen::MatrixXd M = (pb_.c * inv_mu_) * ZtZ_;
  M.diagonal().head(d_).array() += 1.0;
  M.diagonal().array() += 1e-13 * M.diagonal().maxCoeff();
  precond_.compute(M);
  theta_ = theta;
  m_.noalias() = pb_.Z * theta_;
  evaluate();
}

int SmoothedCg::run_stage(int max_steps, double target) {
  h_ = precond_.solve(g_);
  p_ = -h_;
  double gh = g_.dot(h_);
  int steps = 0;
  while (steps < max_steps && gh > 0.0 && smoothed_ - smoothed_dual_ > target) {
    const double t = line_search();
    if (!(t > 0.0)) break;
    theta_ += t * p_;
    m_ += t * s_;
    ++steps;
    evaluate();
    h_old_.swap(h_);
    h_ = precond_.solve(g_);
    const double gh_new = g_.dot(h_);
    const double beta = std::max(0.0, (gh_new - g_.dot(h_old_)) / gh);
    p_ = beta * p_ - h_;
    if (g_.dot(p_) >= 0.0) p_ = -h_;
    gh = gh_new;
  }
  return steps;
}

// At the current margins: a, the gradient, F_mu, P, and for alpha = c a made feasible
// D(alpha) and the smoothed dual D_mu = D - mu / (2c) |alpha|^2. Rows [0, positives) of Z
// are the positive points, so the class sums needed for the projection come out of the
// two halves of Z' a.
void SmoothedCg::evaluate() {
  const int np = pb_.positives, nn = N_ - np;
  r_ = (1.0 - m_.array()) * inv_mu_;
  a_ = r_.max(0.0).min(1.0).matrix();
  const double hinge = r_.max(0.0).sum();
  const double smooth = (r_ >= 1.0).select(r_ - 0.5, 0.5 * a_.array().square()).sum();
  const double spos = a_.head(np).sum(), sneg = a_.tail(nn).sum();
  const double qpos = a_.head(np).squaredNorm(), qneg = a_.tail(nn).squaredNorm();
  const double c = pb_.c;
  vpos_.noalias() = pb_.Z.topLeftCorner(np, d_).transpose() * a_.head(np);
  vneg_.noalias() = pb_.Z.bottomLeftCorner(nn, d_).transpose() * a_.tail(nn);
  const double reg = 0.5 * theta_.head(d_).squaredNorm();
  g_.head(d_) = theta_.head(d_) - c * (vpos_ + vneg_);
  g_[d_] = c * (sneg - spos);  // the last column of Z holds the labels
  primal_ = reg + c * mu_ * hinge;
  smoothed_ = reg + c * mu_ * smooth;
  fpos_ = spos > sneg ? sneg / spos : 1.0;
  fneg_ = sneg > spos ? spos / sneg : 1.0;
  dual_ = c * (fpos_ * spos + fneg_ * sneg) -
          0.5 * c * c * (fpos_ * vpos_ + fneg_ * vneg_).squaredNorm();
  smoothed_dual_ = dual_ - 0.5 * mu_ * c * (fpos_ * fpos_ * qpos + fneg_ * fneg_ * qneg);
}

// phi'(t) for phi(t) = F_mu(theta + t p): continuous, piecewise linear, nondecreasing;
// slope is its derivative on the piece containing t.
double SmoothedCg::derivative(double t, double tPp, double pPp, double& slope) {
  r_ = (1.0 - m_.array() - t * s_.array()) * inv_mu_;
  const double sum = (s_.array() * r_.max(0.0).min(1.0)).sum();
  const double curvature = (r_ > 0.0 && r_ < 1.0).select(s2_, 0.0).sum();
  slope = pPp + pb_.c * inv_mu_ * curvature;
  return tPp + t * pPp - pb_.c * sum;
}

// The exact line search along p_ (line_search.hpp).
double SmoothedCg::line_search() {
  s_.noalias() = pb_.Z * p_;
  s2_ = s_.array().square();
  const double pPp = p_.head(d_).squaredNorm(), tPp = theta_.head(d_).dot(p_.head(d_));
  return exact_line_search([&](double t, double& slope) { return derivative(t, tPp, pPp, slope); });
}

}  // namespace wam::svm::detail
