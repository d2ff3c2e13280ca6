#pragma once
// WA-LQR gains (README.md, "lqr"; docs/dynamics-format.md): from the latent dynamics A~_{l,t} of a
// dynamics file (analysis/dynamics_file.hpp) and the setpoint direction v^z and |e^z| of each
// stage's basis in a basis file (analysis/basis_file.hpp), per (timestep t, action chunk tau) one
// L-step LQR (wamsep/wa_lqr.hpp) with Q_l = q I + q_feature v_l v_l',
// Q_L = q_terminal (q I + q_feature v_L v_L') and r(tau). The gains file: analysis/gains_file.hpp.
#include <cstddef>
#include <string>
#include <vector>

#include "analysis/basis_file.hpp"
#include "analysis/dynamics_file.hpp"
#include "wamsep/wa_lqr.hpp"

namespace wam::analysis {

enum class Setpoint { absolute, nominal };    // beta* = lambda |e^z|, or v^z' z_nominal + lambda |e^z|
enum class ControlMap { subspace, dynamics }; // B~ = I_{d_z} (additive control in span V), or the file's B

struct WaLqrOptions {
  double q = 1.0, q_feature = 0.0, q_terminal = 1.0, lambda = 1.0;
  ControlPenaltySchedule schedule;
  Setpoint setpoint = Setpoint::absolute;
  ControlMap control = ControlMap::subspace;
};

// Throws ParameterError (wamsep/error.hpp) naming the first field out of range, in this order: the
// schedule's (check_penalty_schedule), q, q_feature and q_terminal in [0, kMaxStateWeight],
// |lambda| <= kMaxSetpointStrength, setpoint and control one of their enumerators.
void check_wa_lqr_options(const WaLqrOptions& options);

// "absolute", "nominal"; "subspace", "dynamics": the names the gains file and the CLI use.
const char* setpoint_name(Setpoint setpoint);
const char* control_map_name(ControlMap control);
// The enumerator of a name; ParameterError (Parameter::lqr_setpoint, lqr_control) for another.
Setpoint parse_setpoint(const std::string& name);
ControlMap parse_control_map(const std::string& name);

// The gains and what describes them, as flat row-major arrays with their dimensions
// T (timesteps), H (chunks), L (maps: stages - 1), d_u and d_z.
struct WaLqrGains {
  std::size_t T = 0, H = 0, L = 0;
  Eigen::Index du = 0, dz = 0;
  std::vector<double> penalties;     // [H]: r(tau)
  std::vector<double> K;             // [T, H, L, d_u, d_z]: the feedback gains
  std::vector<double> beta_target;   // [T, L + 1]: beta*
  std::vector<double> beta_nominal;  // [T, L + 1]: v^z' z_nominal (empty without it)
  std::vector<double> feature_cost;  // [T, H]: v_0' P_0 v_0, the optimal cost per unit alpha^2
  std::vector<double> gain_norm;     // [T, H, L]: spectral norm of K
  std::vector<double> radius;        // [T, H, L]: spectral radius of A~ - B~ K
  std::vector<double> open_radius;   // [T, L]: spectral radius of A~

  std::size_t chunk_at(std::size_t t, std::size_t tau) const { return t * H + tau; }                     // into feature_cost
  std::size_t map_at(std::size_t t, std::size_t tau, std::size_t l) const { return chunk_at(t, tau) * L + l; }  // gain_norm, radius
  std::size_t open_at(std::size_t t, std::size_t l) const { return t * L + l; }                          // open_radius
  std::size_t stage_at(std::size_t t, std::size_t stage) const { return t * (L + 1) + stage; }           // beta_target, beta_nominal
};

// check_wa_lqr_options first. InputError naming the dynamics file when the options need what it
// lacks (nominal setpoint without z_nominal, the dynamics' control map without B), when a map or
// latent value is beyond where the arithmetic is exact, or when a quantity of the gains is not finite.
WaLqrGains compute_wa_lqr_gains(const LatentDynamics& dynamics, const std::vector<std::vector<StageBasis>>& bases,
                                const WaLqrOptions& options);

}  // namespace wam::analysis
