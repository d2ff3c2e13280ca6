#pragma once
// The gains file, the lqr command's output (README.md, "lqr"; its names: io/gains_format.hpp;
// python/wamsep/gains.py reads it).
#include <string>
#include <vector>

#include "analysis/wa_lqr_gains.hpp"
#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"

namespace wam::analysis {

// The run's root attributes after the caller's (tool, command): the files, the bases' model,
// perturbation and task (`bases`: the query they were read with), the options and the controller's law.
io::Metadata gains_metadata(const std::string& basis_file, const LatentDynamics& dynamics, const StageQuery& bases,
                            const WaLqrOptions& options);

// Root attributes from metadata, format and format_version; /layers, /timesteps, /r, /chunks,
// /K [T, H_a, L, d_u, d_z], /vz [T, L + 1, d_z], /ez_norm, /beta_target [T, L + 1] (and
// /beta_nominal), /basis_path [T x (L + 1), flattened row-major], /feature_cost [T, H_a],
// /gain_norm, /spectral_radius [T, H_a, L], /open_loop_spectral_radius [T, L].
io::Hdf5Document gains_document(const LatentDynamics& dynamics, const std::vector<std::vector<StageBasis>>& bases, const WaLqrGains& gains,
                                const io::Metadata& metadata);

}  // namespace wam::analysis
