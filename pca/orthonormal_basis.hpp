#pragma once
// Small helpers on orthonormal column sets shared by top_directions and randomized_svd.
#include <Eigen/Dense>

namespace wam::pca {

// Orthonormalises columns [0, count) of V in order (modified Gram-Schmidt, two rounds per column).
// Returns how many leading columns stayed independent; columns from there on are left unspecified
// and must be replaced (complete_orthonormal_basis) by the caller.
Eigen::Index orthonormalize_leading_columns(Eigen::MatrixXd& V, Eigen::Index count);

// Fills columns [first_missing, V.cols()) so that all columns are orthonormal, deterministically:
// each new column is the unit vector e_j least covered by the columns so far (largest residual,
// lowest j on ties), orthogonalised against them. Columns [0, first_missing) must be orthonormal.
void complete_orthonormal_basis(Eigen::MatrixXd& V, Eigen::Index first_missing);

// Flips v so that its largest-magnitude component (lowest index on ties) is positive.
void make_largest_component_positive(Eigen::Ref<Eigen::VectorXd> v);

}  // namespace wam::pca
