#pragma once
// The dynamics file (docs/dynamics-format.md; its names: io/dynamics_format.hpp): the latent maps
// A~_{l,t} of WA-LQR, their reader (lqr, overlap) and the writer of the least-squares fit's file
// (the `dynamics` command; python/wamsep/dynamics.py writes the JVP's).
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"

namespace wam::analysis {

// A dynamics file: stage l is the output of block layers[l]; A[t][l] maps the latent deviation at
// stage l to stage l + 1 (through block layers[l + 1]).
struct LatentDynamics {
  std::string path, model, perturbation, task, source;
  std::vector<int> layers;                              // L + 1 stages
  std::vector<double> timesteps;                        // T
  Eigen::Index dz = 0, du = 0;
  std::vector<std::vector<Eigen::MatrixXd>> A, B;       // [t][l], L each; B empty when the file has none
  std::vector<std::vector<Eigen::VectorXd>> z_nominal;  // [t][l], L + 1 each; empty when the file has none
  // The optional per-input maps /A_inputs [N, T, L, d_z, d_z]: [input][t][l]; empty when absent.
  std::vector<std::vector<std::vector<Eigen::MatrixXd>>> A_inputs;
};

// InputError naming the file and the object when it is not a complete dynamics file of version 1,
// a shape disagrees, a value is not finite, or a layer or timestep appears twice.
LatentDynamics read_latent_dynamics(const std::string& path);

struct DumpDynamics;  // analysis/dump_dynamics.hpp

// The dynamics file of a least-squares fit: root attributes from metadata, then format,
// model, perturbation, task, source = "least-squares"; /layers, /timesteps, /A, /z_nominal and
// /fit/{r2, r2_loo, residual, rank, samples} [T, L] with their axes' labels /fit/timesteps, /fit/maps.
io::Hdf5Document dynamics_document(const DumpDynamics& fit, const io::Metadata& metadata);

// "3->4": the label of the map between two stages' layers.
std::string map_label(int from, int to);

}  // namespace wam::analysis
