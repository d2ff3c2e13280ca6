#pragma once
// WA-LQR gains from files (README.md, "lqr"; docs/dynamics-format.md): the latent dynamics A~_{l,t}
// of a dynamics file, the setpoint direction v^z and |e^z| of each stage's basis in a basis file,
// and per (timestep t, action chunk tau) one L-step LQR (wamsep/wa_lqr.hpp) with
// Q_l = q I + q_feature v_l v_l', Q_L = q_terminal (q I + q_feature v_L v_L') and r(tau).
#include <string>
#include <vector>

#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"
#include "wamsep/wa_lqr.hpp"

namespace wam::analysis {

// A dynamics file (docs/dynamics-format.md): stage l is the output of block layers[l]; A[t][l]
// maps the latent deviation at stage l to stage l + 1 (through block layers[l + 1]).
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
LatentDynamics read_latent_dynamics(const std::string& path);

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
  std::string k_source;     // what fixes k, for messages ("the dynamics file's d_z")
  std::string stage_source = "the dynamics file's stage";  // whose stages they are, for messages
};
// [t][stage]. InputError naming the basis file when none or several match, or when k or D differ.
std::vector<std::vector<StageBasis>> read_stage_bases(const std::string& path, const StageQuery& query);

// read_stage_bases for the dynamics' stages, timesteps and d_z; perturbation and task empty: the
// dynamics file's.
std::vector<std::vector<StageBasis>> read_stage_bases(const std::string& path, const LatentDynamics& dynamics,
                                                      std::string perturbation, std::string task);

enum class Setpoint { absolute, nominal };    // beta* = lambda |e^z|, or v^z' z_nominal + lambda |e^z|
enum class ControlMap { subspace, dynamics }; // B~ = I_{d_z} (additive control in span V), or the file's B

struct WaLqrOptions {
  double q = 1.0, q_feature = 0.0, q_terminal = 1.0, lambda = 1.0;
  ControlPenaltySchedule schedule;
  Setpoint setpoint = Setpoint::absolute;
  ControlMap control = ControlMap::subspace;
};

struct WaLqrGains {
  std::vector<double> penalties;                                // r(tau), H_a
  std::vector<std::vector<LqrSolution>> solutions;              // [t][tau]
  std::vector<std::vector<double>> beta_target;                 // [t][stage]: beta*
  std::vector<std::vector<double>> beta_nominal;                // [t][stage]: v^z' z_nominal (empty without it)
  std::vector<std::vector<double>> feature_cost;                // [t][tau]: v_0' P_0 v_0, the optimal cost per unit alpha^2
  std::vector<std::vector<std::vector<double>>> gain_norm;      // [t][tau][l]: spectral norm of K
  std::vector<std::vector<std::vector<double>>> radius;         // [t][tau][l]: spectral radius of A~ - B~ K
  std::vector<std::vector<double>> open_radius;                 // [t][l]: spectral radius of A~
};

// InputError when the options need what the files lack (nominal setpoint without z_nominal, the
// dynamics' control map without B).
WaLqrGains compute_wa_lqr_gains(const LatentDynamics& dynamics, const std::vector<std::vector<StageBasis>>& bases,
                                const WaLqrOptions& options);

// The gains file (README.md, "lqr"): root attributes from metadata; /layers, /timesteps, /r,
// /K [T, H_a, L, d_u, d_z], /vz [T, L + 1, d_z], /ez_norm, /beta_target [T, L + 1], /basis_path
// [T x (L + 1), flattened row-major], /feature_cost [T, H_a], /gain_norm, /spectral_radius [T, H_a, L],
// /open_loop_spectral_radius [T, L] (and /beta_nominal, /B when used).
io::Hdf5Document gains_document(const LatentDynamics& dynamics, const std::vector<std::vector<StageBasis>>& bases,
                                const WaLqrOptions& options, const WaLqrGains& gains, const io::Metadata& metadata);

}  // namespace wam::analysis
