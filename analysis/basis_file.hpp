#pragma once
// The basis file, the basis command's output (README.md, "basis"; its names: io/basis_format.hpp):
// its writer (basis_document) and its reader by stage (read_stage_bases, for dynamics, lqr and
// overlap; python/wamsep/bases.py reads it whole).
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "analysis/dynamics_file.hpp"
#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"
#include "wamsep/subspace_basis.hpp"

namespace wam::analysis {

// Root attributes from metadata, /bases/<i> per basis (datasets V, singular_values,
// explained_variance_cumulative, ez, vz, ez_norm, actadd, n_rows, rank, layers, tasks; attributes naming
// the job), then /index with one row per basis. io::write_hdf5_file writes it atomically, with the
// attribute "complete" last.
io::Hdf5Document basis_document(const std::vector<BasisJob>& jobs, const std::vector<SubspaceBasis>& bases,
                                const io::Metadata& metadata);

// The basis of one stage, from a basis file's /bases/NNNN.
struct StageBasis {
  std::string path;        // the group in the basis file
  std::string layer_group; // its layer label ("3", "0-9")
  Eigen::VectorXd vz;      // d_z
  double ez_norm = 0.0;
  Eigen::MatrixXd V;       // D x d_z; read only when asked (StageQuery::with_V)
};

// Which stages' bases to find in a basis file: for every timestep and layer the one basis of the
// perturbation and task (empty: any) whose layers hold the layer at that timestep (relative 1e-6).
struct StageQuery {
  std::string perturbation, task;
  std::string model;        // empty: any (the basis file's /index/model)
  std::vector<int> layers;
  std::vector<double> timesteps;
  Eigen::Index k = -1;      // the bases' k must equal it (-1: any, but the same for all)
  Eigen::Index dim = -1;    // with_V: V's D must equal it (-1: any)
  bool with_V = false;
  std::string k_source;     // what fixes k, for messages ("the d_z of dyn.h5")
  std::string stage_source; // whose stages they are, for messages ("a stage of dyn.h5")
};

// The query for the bases of `stages`' stages: its model, perturbation, task, layers and timesteps;
// k its d_z where that is known (dz > 0), else any; messages name its path. Without V.
StageQuery stage_query(const LatentDynamics& stages);

// [t][stage]. InputError naming the basis file when none or several match, or when k or D differ.
std::vector<std::vector<StageBasis>> read_stage_bases(const std::string& path, const StageQuery& query);

}  // namespace wam::analysis
