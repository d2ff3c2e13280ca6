#pragma once
// Fig. 6b's measure (paper App. E; README.md, "overlap"): how much two latent maps share their
// dominant input directions. The top-r right singular vectors W of each map A~ (A~ = U S W',
// Eigen's JacobiSVD) span the directions the map amplifies most; two spans Q_a, Q_b (orthonormal
// columns) overlap by the mean squared cosine of their principal angles, mean_i sigma_i(Q_a' Q_b)^2
// = |Q_a' Q_b|_F^2 / r: 1 for the same span, r / n on average for random r-dim spans of R^n.
#include <Eigen/Dense>

namespace wam::analysis {

// k x r: the right singular vectors of the r largest singular values (r <= A.cols()).
Eigen::MatrixXd top_right_singular_vectors(const Eigen::MatrixXd& A, Eigen::Index r);

// The cosines of the principal angles between span Q_a and span Q_b (orthonormal columns, the same
// rows, r columns each): the singular values of Q_a' Q_b, descending, clipped to [0, 1].
Eigen::VectorXd principal_cosines(const Eigen::MatrixXd& Qa, const Eigen::MatrixXd& Qb);

// The mean of principal_cosines squared.
double subspace_overlap(const Eigen::MatrixXd& Qa, const Eigen::MatrixXd& Qb);

}  // namespace wam::analysis
