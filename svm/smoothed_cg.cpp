// Conjugate-gradient descent on the smoothed hinge, with continuation in the smoothing
// width mu and an exact KKT polish after every continuation stage (scaled_problem.hpp).
//
// The smoothed hinge h_mu(m) = max_{a in [0,1]} a (1 - m) - mu a^2 / 2 is 0 for m >= 1,
// (1 - m)^2 / (2 mu) on the margin band 1 - mu < m < 1 and 1 - m - mu/2 below it, so
// F_mu(theta) = 0.5 |v|^2 + c sum h_mu(z_i' theta) is convex, piecewise quadratic and C^1,
// and its gradient P theta - c Z' a gives multipliers alpha = c a in [0, c].
#include "svm/scaled_problem.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#ifdef SVM_DEBUG
#include <cstdio>
#endif

#ifdef SVM_COUNT
#include <cstdlib>
long g_derivative_calls = 0, g_line_searches = 0, g_polishes = 0, g_stages = 0, g_cert[3] = {0, 0, 0};
#endif
namespace wam::svm::detail {
namespace {

class SmoothedCg {
 public:
  explicit SmoothedCg(const ScaledProblem& pb)
      : pb_(pb), N_(pb.N()), n_(pb.n()), d_(n_ - 1), ZtZ_(pb.Z.transpose() * pb.Z),
        m_(N_), a_(N_), s_(N_), g_(n_), h_(n_), h_old_(n_), p_(n_), vpos_(d_), vneg_(d_),
        r_(N_), s2_(N_), zone_(N_, kOutside) {}

  const Eigen::VectorXd& margins() const { return m_; }
  const Eigen::VectorXd& theta() const { return theta_; }
  const std::vector<signed char>& zones() {
    for (int i = 0; i < N_; ++i) {
      const double r = (1.0 - m_[i]) * inv_mu_;
      zone_[i] = r <= 0.0 ? kOutside : r >= 1.0 ? kInside : kOnMargin;
    }
    return zone_;
  }
  double primal() const { return primal_; }
  double dual() const { return dual_; }
  // The dual point behind dual(): alpha = c a with the heavier class scaled down.
  Eigen::VectorXd alpha() const {
    Eigen::VectorXd alpha = pb_.c * a_;
    alpha.head(pb_.positives) *= fpos_;
    alpha.tail(N_ - pb_.positives) *= fneg_;
    return alpha;
  }

  void start_stage(const Eigen::VectorXd& theta, double mu) {
    mu_ = mu;
    inv_mu_ = 1.0 / mu;
    // Preconditioner: an upper bound of the Hessian (every point on the band), so the
    // bias and weights are on the same footing whatever c / mu is.
    Eigen::MatrixXd M = (pb_.c * inv_mu_) * ZtZ_;
    M.diagonal().head(d_).array() += 1.0;
    M.diagonal().array() += 1e-13 * M.diagonal().maxCoeff();
    precond_.compute(M);
    theta_ = theta;
    m_.noalias() = pb_.Z * theta_;
    gradient();
  }

  // Polak-Ribiere+ CG until the smoothed duality gap F_mu - D_mu is below target (or
  // max_steps). Once the zones stop changing F_mu is one quadratic: n steps minimise it.
  int run_stage(int max_steps, double target) {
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
      gradient();
      h_old_.swap(h_);
      h_ = precond_.solve(g_);
      const double gh_new = g_.dot(h_);
      const double beta = std::max(0.0, (gh_new - g_.dot(h_old_)) / gh);
      p_ = beta * p_ - h_;
      if (g_.dot(p_) >= 0.0) p_ = -h_;
      gh = gh_new;
#ifdef SVM_DEBUG
      if (steps < 6 || steps % 50 == 0) std::fprintf(stderr, "    step %d t %g gh %g beta %g F %.12g Dmu %.12g P %.12g D %.12g\n", steps, t, gh, beta, smoothed_, smoothed_dual_, primal_, dual_);
#endif
    }
    return steps;
  }

 private:
  // At the current margins: a, zones, the gradient, F_mu, P, and the dual values of
  // alpha = c a made feasible (D, and D_mu = D - mu / (2c) |alpha|^2 of the smoothed dual).
  void gradient() {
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

  // phi'(t) for phi(t) = F_mu(theta + t p): continuous, piecewise linear, nondecreasing.
  double derivative(double t, double tPp, double pPp, double& slope) {
#ifdef SVM_COUNT
    ++g_derivative_calls;
#endif
    r_ = (1.0 - m_.array() - t * s_.array()) * inv_mu_;
    const double sum = (s_.array() * r_.max(0.0).min(1.0)).sum();
    const double curvature = (r_ > 0.0 && r_ < 1.0).select(s2_, 0.0).sum();
    slope = pPp + pb_.c * inv_mu_ * curvature;
    return tPp + t * pPp - pb_.c * sum;
  }

  // Exact line search for the root of phi': Newton (exact within one linear piece) where it
  // stays inside the bracket and shrinks it fast, the Illinois variant of regula falsi else.
  double line_search() {
#ifdef SVM_COUNT
    ++g_line_searches;
#endif
    s_.noalias() = pb_.Z * p_;
    s2_ = s_.array().square();
    const double pPp = p_.head(d_).squaredNorm(), tPp = theta_.head(d_).dot(p_.head(d_));
    double slope = 0.0;
    const double d0 = derivative(0.0, tPp, pPp, slope);
    if (!(d0 < 0.0)) return 0.0;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    double lo = 0.0, dlo = d0, hi = kInf, dhi = 0.0, width = kInf;
    int side = 0;  // which end moved last: -1 lo, +1 hi
    bool newton_ok = true;
    double t = slope > 0.0 ? -d0 / slope : 1.0;
    for (int k = 0; k < 100; ++k) {
      const double dt = derivative(t, tPp, pPp, slope);
      if (std::abs(dt) <= 1e-13 * std::abs(d0)) return t;
      if (dt < 0.0) {
        lo = t, dlo = dt;
        if (side < 0) dhi *= 0.5;
        side = -1;
      } else {
        hi = t, dhi = dt;
        if (side > 0) dlo *= 0.5;
        side = 1;
      }
      const double newton = slope > 0.0 ? t - dt / slope : kInf;
      if (hi == kInf) {
        t = newton > lo && newton < kInf ? newton : 4.0 * lo;
        continue;
      }
      if (hi - lo <= 1e-15 * hi) break;
      newton_ok = newton_ok && hi - lo <= 0.5 * width;
      width = hi - lo;
      if (newton_ok && newton > lo && newton < hi) {
        t = newton;
      } else {
        t = lo - dlo * (hi - lo) / (dhi - dlo);
        if (!(t > lo && t < hi)) t = 0.5 * (lo + hi);
        newton_ok = true;
      }
    }
    return lo > 0.0 ? lo : (hi < kInf ? hi : 0.0);
  }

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

struct Best {
  Eigen::VectorXd theta, alpha;
  double primal = std::numeric_limits<double>::infinity();
  double dual = -std::numeric_limits<double>::infinity();
  double gap() const { return (primal - dual) / std::max(primal, 1e-12); }
  void offer_primal(const Eigen::VectorXd& t, double p) {
    if (p < primal) theta = t, primal = p;
  }
  void offer_dual(const Eigen::VectorXd& a, double dv) {
    if (dv > dual) alpha = a, dual = dv;
  }
};

// Where c is large the true objective is far below c * N * eps, so margins that round to
// just under 1 would dominate it: scale theta up by a few ulps when that lowers P.
double inflate_margins(const ScaledProblem& pb, Eigen::VectorXd& theta, Eigen::VectorXd& m) {
  double best = primal_objective(pb, theta, m), best_factor = 1.0;
  const int d = pb.n() - 1;
  for (double inflate = 4.0 * 0x1p-52; inflate < 1e-10; inflate *= 4.0) {
    const double hinge = (1.0 - (1.0 + inflate) * m.array()).max(0.0).sum();
    const double p = 0.5 * (1.0 + inflate) * (1.0 + inflate) * theta.head(d).squaredNorm() +
                     pb.c * hinge;
    if (p < best) best = p, best_factor = 1.0 + inflate;
  }
  theta *= best_factor;
  m *= best_factor;
  return best;
}


// Up to this c the smoothed problem is well enough conditioned to be solved directly.
constexpr double kDirectC = 1e3;

// Polishes on the partition of `zones` (if given) and, for large c where margins of points
// on the margin are 1 to rounding, on margin bands around 1; offers
// the candidates to best and moves theta to the best polished point if it beats p_theta.
// Partitions equal to `last` (the previous one polished) are skipped.
void polish(const ScaledProblem& pb, const Eigen::VectorXd& theta_in, const Eigen::VectorXd& m,
            const std::vector<signed char>* zones, double tolerance, Best& best,
            Eigen::VectorXd& theta, double p_theta, std::vector<signed char>& last) {
  const int N = pb.N();
  std::vector<signed char> zone(N);
  Eigen::VectorXd polished, alpha, margins;
  for (double band : {0.0, 1e-9, 1e-6}) {
    if (band == 0.0 ? zones == nullptr : pb.c <= kDirectC) continue;
    for (int i = 0; i < N; ++i) {
      const Zone by_band = m[i] < 1.0 - band ? kInside : m[i] > 1.0 + band ? kOutside : kOnMargin;
      zone[i] = band == 0.0 ? (*zones)[i] : static_cast<signed char>(by_band);
    }
    if (zone == last) continue;
    last = zone;
#ifdef SVM_COUNT
    ++g_polishes;
#endif
    if (!polish_on_partition(pb, theta_in, m, zone, polished, alpha)) continue;
    margins.noalias() = pb.Z * polished;
    const double p = inflate_margins(pb, polished, margins);
    best.offer_primal(polished, p);
    best.offer_dual(alpha, project_and_dual(pb, alpha));
#ifdef SVM_DEBUG
    std::fprintf(stderr, "   band %g P %.12g gap %g\n", band, p, best.gap());
#endif
    if (p < p_theta) theta = polished, p_theta = p;  // warm start from the better point
    if (best.gap() <= tolerance) {
#ifdef SVM_COUNT
      ++g_cert[band == 0.0 ? 0 : band == 1e-9 ? 1 : 2];
#endif
      return;
    }
  }
}

// Continuation in mu at one value of c, from theta (updated to the warm start reached).
int solve_level(const ScaledProblem& pb, double tolerance, int max_iterations, Best& best,
                Eigen::VectorXd& theta) {
  SmoothedCg cg(pb);
  std::vector<signed char> last;
  int iterations = 0;
#ifdef SVM_COUNT
  const double mu0 = std::getenv("MU0") ? std::atof(std::getenv("MU0")) : 0.03;
  const double muf = std::getenv("MUF") ? std::atof(std::getenv("MUF")) : 0.1;
#else
  const double mu0 = 0.03, muf = 0.1;
#endif
  for (double mu = mu0; mu > 1e-15 && best.gap() > tolerance && iterations < max_iterations;
       mu *= muf) {
    cg.start_stage(theta, mu);
#ifdef SVM_COUNT
    ++g_stages;
#endif
    // Margins within ~mu / 10 of the smoothed optimum's on the band: F_mu - F_mu* <= c mu / 200.
    const double target = std::max(0.005 * pb.c * mu, 0.1 * tolerance * cg.primal());
    iterations += cg.run_stage(std::min(50 * pb.n(), max_iterations - iterations), target);
    theta = cg.theta();
    best.offer_primal(theta, cg.primal());
    best.offer_dual(cg.alpha(), cg.dual());
#ifdef SVM_DEBUG
    std::fprintf(stderr, "c %g mu %g it %d P %.12g D %.12g\n", pb.c, mu, iterations, cg.primal(), cg.dual());
#endif
    polish(pb, cg.theta(), cg.margins(), &cg.zones(), tolerance, best, theta, cg.primal(), last);
  }
  return iterations;
}

}  // namespace

ScaledSolution solve_scaled(const ScaledProblem& pb, double tolerance, int max_iterations) {
  // Large c (points far from unit RMS, c = C s^2) makes the smoothed problem a stiff penalty
  // problem; follow the regularisation path instead, c = 1e3, 1e5, ... up to c, each level
  // warm-started and first tried by a polish on the previous level's partition.
  constexpr double kStep = 100.0;
  ScaledProblem level = pb;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(pb.n()), margins(pb.N());
  Best best;
  int iterations = 0;
  for (double c = std::min(pb.c, kDirectC);; c = std::min(pb.c, c * kStep)) {
    level.c = c;
    // The previous level's dual point stays feasible (the box only grows).
    Eigen::VectorXd alpha = best.alpha.size() ? best.alpha : Eigen::VectorXd::Zero(pb.N());
    best = Best{};
    margins.noalias() = pb.Z * theta;
    const double p_start = primal_objective(level, theta, margins);
    best.offer_primal(theta, p_start);  // from w = 0, b = 0: every hinge is 1
    best.offer_dual(alpha, project_and_dual(level, alpha));
    std::vector<signed char> last;
    if (c > kDirectC) polish(level, theta, margins, nullptr, tolerance, best, theta, p_start, last);
    if (best.gap() > tolerance) {
      iterations += solve_level(level, tolerance, max_iterations - iterations, best, theta);
    }
    if (c >= pb.c) break;
    theta = best.theta;
  }
  return {best.theta, best.alpha, best.primal, best.dual, iterations};
}

}  // namespace wam::svm::detail
