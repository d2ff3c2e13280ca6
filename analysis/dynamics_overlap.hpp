#pragma once
// The Fig. 6b matrix from dynamics files (README.md, "overlap"): per timestep t and map l, the
// overlap (analysis/subspace_overlap.hpp) of the top-r right singular subspaces of A~_{l,t} between
// every pair of sources: each file's /A (one source per file: e.g. one file per task) or every
// per-input map of each file's /A_inputs (how much the inputs' dynamics share their directions).
// Sources in one basis' coordinates (the same model, perturbation and task) are compared in the
// latent space; with a basis file, every source's singular vectors W are lifted to activation
// space as V_l W (V_l: the basis of the map's input stage), so that sources from different tasks'
// bases can be compared; without one, files of different tasks are refused.
#include <cstdint>
#include <string>
#include <vector>

#include "analysis/basis_file.hpp"
#include "analysis/dynamics_file.hpp"
#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"

namespace wam::analysis {

enum class OverlapSources { files, inputs };

struct OverlapOptions {
  Eigen::Index top = 16;             // r
  OverlapSources sources = OverlapSources::files;
  std::string bases_path;            // empty: compare in the latent coordinates
};

struct OverlapSource {
  std::string label, file;
  std::int64_t input = -1;           // the index into the file's /A_inputs; -1: its /A
};

struct DynamicsOverlap {
  std::string model, perturbation;
  std::vector<OverlapSource> sources;
  std::vector<int> layers;           // L + 1 stages
  std::vector<double> timesteps;
  Eigen::Index top = 0, dz = 0, space_dim = 0;  // r; d_z; the dimension compared in (d_z, or D when lifted)
  bool lifted = false;
  double chance = 0.0;               // r / space_dim: the expected overlap of random r-dim subspaces
  std::vector<std::vector<Eigen::MatrixXd>> overlap;  // [t][l]: N x N, symmetric, 1 on the diagonal
  std::vector<std::vector<double>> mean_off_diagonal; // [t][l]
};

// InputError naming the file and the HDF5 object when the files' model, perturbation, layers or
// timesteps differ, when --sources inputs finds no /A_inputs, or when their tasks differ (maps in
// different bases' coordinates) and no basis file is given; std::invalid_argument when there are
// fewer than two sources or top is not 1 .. d_z (the CLI checks both first).
DynamicsOverlap compute_dynamics_overlap(const std::vector<LatentDynamics>& files, const OverlapOptions& options);

// One row per (timestep, map, source_a, source_b), every ordered pair and the diagonal.
io::ResultTable overlap_table(const DynamicsOverlap& overlap);
// /overlap [T, L, N, N] with the labels /timesteps, /maps, /sources (and /source_file,
// /source_input), /mean_off_diagonal [T, L].
io::Hdf5Document overlap_document(const DynamicsOverlap& overlap);

}  // namespace wam::analysis
