// The fast path of solve_scaled for few dimensions (n = d + 1 <= 4) and c <= kDirectC
// (scaled_problem.hpp): the same algorithm as smoothed_cg.cpp + solve_scaled.cpp (continuation
// in mu from 0.03, preconditioned Polak-Ribiere+ CG with exact line searches on F_mu, a KKT
// polish on the band's partition after every stage, the same stopping rules), written for
// these sizes: fixed-size n-vectors and n x n matrices (the preconditioner's LDLT, the
// polish's Cholesky factor where Z_M'Z_M is well conditioned, else its eigen-decompositions),
// one buffer allocated per call, and the passes over the points as '#pragma omp simd' loops over one
// column at a time (compiled with -fopenmp-simd, no OpenMP runtime, and -fno-trapping-math, without
// which GCC leaves the clamps of the hinge's pointwise passes as branches). Those passes write their
// terms and the sums follow in index order, one add at a time: a vector reduction would reorder
// them and move the last bits of every solve. The line search is the
// general path's own template (line_search.hpp). The partition polish stays written out for these
// sizes: the same statements as kkt_polish.cpp's, but one template for both changed where GCC
// contracts a*b+c into FMAs (-march=native), and with it the last bits of w and b.
// The certificate is computed the same way: the best primal point and the best feasible dual
// point, gap (P - D) / max(P, 1e-12). Where it is not within tolerance the caller runs the
// general path from the start, so the fast path can cost time but never the contract.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "svm/line_search.hpp"
#include "svm/scaled_problem.hpp"

namespace wam::svm::detail {
namespace {

constexpr double kFirstMu = 0.03, kLastMu = 1e-15;

template <int n>
class SmallSolver {
  static constexpr int d = n - 1;
  using Vec = Eigen::Matrix<double, n, 1>;
  using Mat = Eigen::Matrix<double, n, n>;

 public:
  SmallSolver(const ScaledProblem& pb, double tolerance)
      : N_(pb.N()), np_(pb.positives), c_(pb.c), tol_(tolerance),
        buf_(8 * static_cast<std::size_t>(N_)), zone_(N_), last_(N_, -1) {
    for (int j = 0; j < n; ++j) z_[j] = pb.Z.data() + static_cast<std::ptrdiff_t>(j) * N_;
    m_ = buf_.data();
    s_ = m_ + N_;
    alpha_ = s_ + N_;
    best_alpha_ = alpha_ + N_;
    pm_ = best_alpha_ + N_;
    a_ = pm_ + N_;
    terms_ = a_ + N_;
    more_terms_ = terms_ + N_;
    ZtZ_.setZero();
    for (int i = 0; i < N_; ++i) ZtZ_.template selfadjointView<Eigen::Lower>().rankUpdate(row(i));
    ZtZ_ = ZtZ_.template selfadjointView<Eigen::Lower>();
  }

  // Returns the iterations taken; best_* hold the result.
  int solve(int max_iterations) {
    Vec theta = Vec::Zero();
    // The start w = 0, b = 0: P = c N, and the dual point alpha = 0 (D = 0).
    best_theta_ = theta;
    margins(theta, m_);
    offer_primal(theta, primal_objective(theta, m_));
    std::fill(best_alpha_, best_alpha_ + N_, 0.0);
    best_dual_ = 0.0;
    int iterations = 0;
    for (double mu = kFirstMu; mu >= kLastMu && gap() > tol_ && iterations < max_iterations;
         mu *= 0.1) {
      mu_ = mu;
      inv_mu_ = 1.0 / mu;
      margins(theta, m_);
      evaluate(theta);
      const double target = std::max(0.005 * c_ * mu, 0.1 * tol_ * primal_);
      iterations += run_stage(theta, std::min(50 * n, max_iterations - iterations), target);
      offer_primal(theta, primal_);
      smoothed_alpha();
      offer_dual(alpha_, dual_);
      polish_stage(theta);
    }
    return iterations;
  }

  double gap() const {
    return std::isfinite(best_primal_) ? (best_primal_ - best_dual_) / std::max(best_primal_, 1e-12)
                                       : std::numeric_limits<double>::infinity();
  }

  void result(ScaledSolution& out, int iterations) const {
    out.theta = best_theta_;
    out.alpha = Eigen::Map<const Eigen::VectorXd>(best_alpha_, N_);
    out.primal = best_primal_;
    out.dual = best_dual_;
    out.iterations = iterations;
  }

 private:
  Vec row(int i) const {
    Vec z;
    for (int j = 0; j < n; ++j) z[j] = z_[j][i];
    return z;
  }

  // One pass per column (local pointers and coefficients, so that the loops vectorise over i).
  void margins(const Vec& theta, double* __restrict out) const {
    const int N = N_;
    {
      const double* __restrict z = z_[0];
      const double t = theta[0];
#pragma omp simd
      for (int i = 0; i < N; ++i) out[i] = z[i] * t;
    }
    for (int j = 1; j < n; ++j) {
      const double* __restrict z = z_[j];
      const double t = theta[j];
#pragma omp simd
      for (int i = 0; i < N; ++i) out[i] += z[i] * t;
    }
  }

  double primal_objective(const Vec& theta, const double* m) const {
    double hinge = 0.0;
    for (int i = 0; i < N_; ++i) hinge += std::max(0.0, 1.0 - m[i]);
    return 0.5 * theta.template head<d>().squaredNorm() + c_ * hinge;
  }

  void offer_primal(const Vec& theta, double p) {
    if (std::isfinite(p) && p < best_primal_) best_theta_ = theta, best_primal_ = p;
  }
  void offer_dual(const double* alpha, double dv) {
    if (std::isfinite(dv) && dv > best_dual_) {
      std::copy(alpha, alpha + N_, best_alpha_);
      best_dual_ = dv;
    }
  }

  // At theta with margins m_: a = clamp((1 - m) / mu, 0, 1), the gradient g_, F_mu, P, and
  // the dual values of alpha = c a made feasible (smoothed_cg.cpp's evaluate).
  void evaluate(const Vec& theta) {
    double hinge = 0.0, smooth = 0.0, qpos = 0.0, qneg = 0.0;
    Vec gpos, gneg;
    class_sums(0, np_, hinge, smooth, qpos, gpos);
    class_sums(np_, N_, hinge, smooth, qneg, gneg);
    const double c = c_;
    const double reg = 0.5 * theta.template head<d>().squaredNorm();
    g_ = -c * (gpos + gneg);
    g_.template head<d>() += theta.template head<d>();
    primal_ = reg + c * mu_ * hinge;
    smoothed_ = reg + c * mu_ * smooth;
    const double spos = gpos[d], sneg = -gneg[d];  // the last column of Z holds the labels
    fpos_ = spos > sneg ? sneg / spos : 1.0;
    fneg_ = sneg > spos ? spos / sneg : 1.0;
    const Eigen::Matrix<double, d, 1> v =
        fpos_ * gpos.template head<d>() + fneg_ * gneg.template head<d>();
    dual_ = c * (fpos_ * spos + fneg_ * sneg) - 0.5 * c * c * v.squaredNorm();
    smoothed_dual_ = dual_ - 0.5 * mu_ * c * (fpos_ * fpos_ * qpos + fneg_ * fneg_ * qneg);
  }

  // Over the rows [begin, end): adds sum h (in units of mu), sum of the smoothed hinge and
  // sum a^2 to hinge, smooth and q, and writes sum a z to g.
  void class_sums(int begin, int end, double& hinge, double& smooth, double& q, Vec& g) const {
    const double* __restrict m = m_;
    double* __restrict a = a_;
    double* __restrict above = terms_;       // max(r, 0)
    double* __restrict smoothed = more_terms_;  // the smoothed hinge
    const double inv_mu = inv_mu_;
#pragma omp simd
    for (int i = begin; i < end; ++i) {
      const double r = (1.0 - m[i]) * inv_mu;
      const double positive = r < 0.0 ? 0.0 : r;  // std::max(r, 0.0), as a select
      const double ai = 1.0 < positive ? 1.0 : positive;
      const double linear = r - 0.5, quadratic = 0.5 * ai * ai;  // both arms first: a select, no branch
      above[i] = positive;
      smoothed[i] = r >= 1.0 ? linear : quadratic;
      a[i] = ai;
    }
    double h = 0.0, sm = 0.0, qq = 0.0;
    for (int i = begin; i < end; ++i) {
      h += above[i];
      sm += smoothed[i];
      qq += a[i] * a[i];
    }
    hinge += h;
    smooth += sm;
    q += qq;
    for (int j = 0; j < n; ++j) {
      const double* __restrict z = z_[j];
      double acc = 0.0;
#pragma omp simd reduction(+ : acc)
      for (int i = begin; i < end; ++i) acc += a[i] * z[i];
      g[j] = acc;
    }
  }

  void smoothed_alpha() {
    for (int i = 0; i < N_; ++i) {
      const double a = std::clamp((1.0 - m_[i]) * inv_mu_, 0.0, 1.0);
      alpha_[i] = c_ * a * (i < np_ ? fpos_ : fneg_);
    }
  }

  // smoothed_cg.cpp's run_stage: Polak-Ribiere+ CG preconditioned by the Hessian bound
  // M = P + (c / mu) Z'Z (every point on the band), exact line searches.
  int run_stage(Vec& theta, int max_steps, double target) {
    Mat M = (c_ * inv_mu_) * ZtZ_;
    M.diagonal().template head<d>().array() += 1.0;
    M.diagonal().array() += 1e-13 * M.diagonal().maxCoeff();
    const Eigen::LDLT<Mat> precond(M);
    Vec h = precond.solve(g_), p = -h;
    double gh = g_.dot(h);
    int steps = 0;
    while (steps < max_steps && gh > 0.0 && smoothed_ - smoothed_dual_ > target) {
      const double t = line_search(theta, p);
      if (!(t > 0.0)) break;
      theta += t * p;
      double* m = m_;
      const double* s = s_;
#pragma omp simd
      for (int i = 0; i < N_; ++i) m[i] += t * s[i];
      ++steps;
      evaluate(theta);
      const Vec h_old = h;
      h = precond.solve(g_);
      const double gh_new = g_.dot(h);
      const double beta = std::max(0.0, (gh_new - g_.dot(h_old)) / gh);
      p = beta * p - h;
      if (g_.dot(p) >= 0.0) p = -h;
      gh = gh_new;
    }
    return steps;
  }

  // phi'(t) for phi(t) = F_mu(theta + t p): continuous, piecewise linear, nondecreasing;
  // slope is its derivative on the piece containing t.
  double derivative(double t, double tPp, double pPp, double& slope) const {
    const double* __restrict m = m_;
    const double* __restrict s = s_;
    double* __restrict clamped = terms_;
    double* __restrict band = more_terms_;  // s_i^2 where 0 < r_i < 1
    const double inv_mu = inv_mu_;
    const int N = N_;
#pragma omp simd
    for (int i = 0; i < N; ++i) {
      const double r = (1.0 - m[i] - t * s[i]) * inv_mu;
      const double positive = r < 0.0 ? 0.0 : r;
      const double square = s[i] * s[i];
      clamped[i] = 1.0 < positive ? 1.0 : positive;
      band[i] = (r > 0.0) & (r < 1.0) ? square : 0.0;
    }
    double sum = 0.0, curvature = 0.0;
    for (int i = 0; i < N; ++i) {
      sum += s[i] * clamped[i];
      curvature += band[i];
    }
    slope = pPp + c_ * inv_mu * curvature;
    return tPp + t * pPp - c_ * sum;
  }

  // The exact line search along p (line_search.hpp), as smoothed_cg.cpp's.
  double line_search(const Vec& theta, const Vec& p) {
    margins(p, s_);
    const double pPp = p.template head<d>().squaredNorm();
    const double tPp = theta.template head<d>().dot(p.template head<d>());
    return exact_line_search([&](double t, double& slope) { return derivative(t, tPp, pPp, slope); });
  }

  // After a stage at theta (margins m_): the polish on the band's partition, as
  // solve_scaled.cpp's polish with zones given and c <= kDirectC.
  void polish_stage(Vec& theta) {
    for (int i = 0; i < N_; ++i) {
      const double r = (1.0 - m_[i]) * inv_mu_;
      zone_[i] = r <= 0.0 ? kOutside : r >= 1.0 ? kInside : kOnMargin;
    }
    if (zone_ == last_) return;
    last_ = zone_;
    Vec polished;
    if (!polish_on_partition(theta, polished)) return;
    margins(polished, pm_);
    const double p = inflate_margins(polished, pm_);
    offer_primal(polished, p);
    offer_dual(alpha_, project_and_dual(alpha_));
    if (p < primal_) theta = polished;
  }

  // kkt_polish.cpp's polish_on_partition in fixed sizes; writes the multipliers to alpha_.
  bool polish_on_partition(const Vec& theta, Vec& theta_out) {
    const double c = c_;
    Vec g_inside = Vec::Zero(), q = Vec::Zero();
    Mat G = Mat::Zero();
    int on_margin = 0;
    for (int i = 0; i < N_; ++i) {
      if (zone_[i] == kInside) {
        g_inside += row(i);
      } else if (zone_[i] == kOnMargin) {
        ++on_margin;
        const Vec z = row(i);
        G.template selfadjointView<Eigen::Lower>().rankUpdate(z);
        q += z * (1.0 - m_[i]);
      }
    }
    G = G.template selfadjointView<Eigen::Lower>();
    if (on_margin >= n) {
      // Usually G is well conditioned: then its pseudo-inverse is its inverse and a Cholesky
      // factor does what the eigen-decomposition below does, at a fraction of the cost.
      const Eigen::LLT<Mat> llt(G);
      if (llt.info() == Eigen::Success && llt.rcond() > 1e-8) {
        theta_out = theta + llt.solve(q);
        Vec residual = theta_out;
        residual[d] = 0.0;
        residual -= c * g_inside;
        const Vec u = llt.solve(residual);
        return finish_polish(theta_out, u);
      }
    }
    const Eigen::SelfAdjointEigenSolver<Mat> eig(G);
    const Vec& lambda = eig.eigenvalues();
    const Mat& V = eig.eigenvectors();
    const double threshold = 1e-11 * std::max(lambda.maxCoeff(), 0.0);
    Vec inv_lambda = Vec::Zero();  // 1 / lambda on the range of Z_M', 0 on the free directions
    Mat free = V;
    int rank = 0;
    for (int k = 0; k < n; ++k) {
      if (lambda[k] > threshold && lambda[k] > 0.0) {
        inv_lambda[k] = 1.0 / lambda[k];
        free.col(k).setZero();
        ++rank;
      }
    }
    auto pinv_G = [&](const Vec& r) -> Vec {
      return V * (inv_lambda.array() * (V.transpose() * r).array()).matrix();
    };
    theta_out = theta + pinv_G(q);
    if (rank < n) {
      Vec Ptheta = theta_out;
      Ptheta[d] = 0.0;
      Mat PF = free;
      PF.row(d).setZero();
      const Mat A = PF.transpose() * PF;
      const Vec r = free.transpose() * (c * g_inside - Ptheta);
      const Eigen::SelfAdjointEigenSolver<Mat> eigA(A);
      const double thrA = 1e-11 * std::max(eigA.eigenvalues().maxCoeff(), 0.0);
      Vec beta = Vec::Zero();
      for (int k = 0; k < n; ++k) {
        const double l = eigA.eigenvalues()[k];
        if (l > thrA && l > 0.0) {
          beta += eigA.eigenvectors().col(k) * (eigA.eigenvectors().col(k).dot(r) / l);
        }
      }
      theta_out += free * beta;
    }
    Vec residual = theta_out;
    residual[d] = 0.0;
    residual -= c * g_inside;
    return finish_polish(theta_out, pinv_G(residual));
  }

  // The multipliers alpha = c inside, z'u on the margin, 0 outside, clipped to [0, c].
  bool finish_polish(const Vec& theta_out, const Vec& u) {
    const double c = c_;
    bool finite = theta_out.allFinite();
    for (int i = 0; i < N_; ++i) {
      const double a = zone_[i] == kInside ? c : zone_[i] == kOnMargin ? row(i).dot(u) : 0.0;
      alpha_[i] = std::clamp(a, 0.0, c);
      finite = finite && std::isfinite(alpha_[i]);
    }
    return finite;
  }

  // kkt_polish.cpp's project_and_dual on alpha (positives first).
  double project_and_dual(double* alpha) const {
    double pos = 0.0, neg = 0.0;
    for (int i = 0; i < np_; ++i) pos += alpha[i];
    for (int i = np_; i < N_; ++i) neg += alpha[i];
    if (pos > neg) {
      for (int i = 0; i < np_; ++i) alpha[i] *= neg / pos;
    } else if (neg > pos) {
      for (int i = np_; i < N_; ++i) alpha[i] *= pos / neg;
    }
    double sum = 0.0;
    Vec v = Vec::Zero();
    for (int i = 0; i < N_; ++i) {
      sum += alpha[i];
      v += alpha[i] * row(i);
    }
    return sum - 0.5 * v.template head<d>().squaredNorm();
  }

  // solve_scaled.cpp's inflate_margins.
  double inflate_margins(Vec& theta, double* m) const {
    double best = primal_objective(theta, m), best_factor = 1.0;
    const double reg = theta.template head<d>().squaredNorm();
    for (double inflate = 0x1p-50; inflate < 1e-10; inflate *= 4.0) {
      double hinge = 0.0;
      for (int i = 0; i < N_; ++i) hinge += std::max(0.0, 1.0 - (1.0 + inflate) * m[i]);
      const double p = 0.5 * (1.0 + inflate) * (1.0 + inflate) * reg + c_ * hinge;
      if (p < best) best = p, best_factor = 1.0 + inflate;
    }
    if (best_factor != 1.0) {
      theta *= best_factor;
      for (int i = 0; i < N_; ++i) m[i] *= best_factor;
    }
    return best;
  }

  const int N_, np_;
  const double c_, tol_;
  const double* z_[n];
  std::vector<double> buf_;
  double *m_, *s_, *alpha_, *best_alpha_, *pm_, *a_;
  double *terms_, *more_terms_;  // a pass's pointwise terms, summed in index order after it
  std::vector<signed char> zone_, last_;
  double mu_ = 1.0, inv_mu_ = 1.0;
  Vec g_;
  Mat ZtZ_;
  double primal_ = 0.0, smoothed_ = 0.0, dual_ = 0.0, smoothed_dual_ = 0.0;
  double fpos_ = 1.0, fneg_ = 1.0;
  Vec best_theta_;
  double best_primal_ = std::numeric_limits<double>::infinity();
  double best_dual_ = -std::numeric_limits<double>::infinity();
};

template <int n>
bool run_small(const ScaledProblem& pb, double tolerance, int max_iterations, ScaledSolution& out) {
  SmallSolver<n> solver(pb, tolerance);
  const int iterations = solver.solve(max_iterations);
  solver.result(out, iterations);
  return solver.gap() <= tolerance;
}

}  // namespace

bool solve_small(const ScaledProblem& pb, double tolerance, int max_iterations,
                 ScaledSolution& out) {
  switch (pb.n()) {
    case 2: return run_small<2>(pb, tolerance, max_iterations, out);
    case 3: return run_small<3>(pb, tolerance, max_iterations, out);
    case 4: return run_small<4>(pb, tolerance, max_iterations, out);
    default: return false;
  }
}

}  // namespace wam::svm::detail
