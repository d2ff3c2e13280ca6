#pragma once
// WA-LQR's latent dynamics without the model (README.md, "dynamics"; docs/dynamics-format.md): per
// timestep t and pair of consecutive selected layers (stage l -> l + 1), the least-squares map
// dz_{l+1} ~ A~_{l,t} dz_l over a dump's samples in the coordinates of a basis file's V, with
// its fit quality. The samples (DynamicsSamples):
//   pairs   (default) each contrast pair (i, j) of each task: dz_l = V_l'(x+_i - x-_j), the pooled
//           activations at stage l: the perturbed-minus-clean deviation the controller acts on;
//   centred every pos and neg sample: dz_l = V_l'(x_l - mean of the clean (pos) samples).
// The nominal latent state z_nominal = V_l' (mean of the clean samples), either way.
#include <cstdint>
#include <string>
#include <vector>

#include "analysis/basis_file.hpp"
#include "analysis/dynamics_file.hpp"
#include "analysis/linear_map_fit.hpp"
#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"
#include "wamsep/metric_sweep.hpp"

namespace wam::analysis {

enum class DynamicsSamples { pairs, centred };
const char* dynamics_samples_name(DynamicsSamples samples);

struct DumpDynamicsOptions {
  DynamicsSamples samples = DynamicsSamples::pairs;
  double ridge = 0.0;  // fit_linear_map's, relative to the mean eigenvalue of X'X
};

struct DumpDynamics {
  LatentDynamics dynamics;                        // source "least-squares"; A and z_nominal
  std::vector<std::vector<LinearMapFit>> fits;    // [t][l]
  std::vector<std::vector<StageBasis>> bases;     // [t][stage], with V
  std::vector<std::string> tasks;                 // the tasks whose samples were used
  std::int64_t samples = 0;                       // per fit
};

// The task label the basis file gives the group's tasks: the name, or the names '+'-joined in dump
// order (basis --pool-tasks).
std::string pooled_task_label(const io::DumpSet& dumps, const TaskGroup& group);

// group: one (model, perturbation) of select_task_groups with at least two selected layers (the
// stages, in ascending layer order) and every selected task's samples together; the bases are the
// basis file's for the group's perturbation and pooled_task_label. InputError naming the dump and
// the stage when a fit is underdetermined (ridge 0 and fewer independent samples than d_z), naming
// the basis file when a basis is missing or its D is not the dump's.
DumpDynamics fit_dump_dynamics(const io::DumpSet& dumps, const TaskGroup& group, const std::string& basis_path,
                               const DumpDynamicsOptions& options);

// Its file: dynamics_document (analysis/dynamics_file.hpp).

}  // namespace wam::analysis
