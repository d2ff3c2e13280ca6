#pragma once
// The gains file, the `lqr` command's output (README.md, "lqr"): the names of its objects, in one
// place. Written by analysis/gains_file.cpp (gains_document, gains_metadata), read by
// python/wamsep/gains.py (read_gains) through python/wamsep/_formats.py, which
// python/format_names.cmake generates from this header (keep each name on one line as below).
namespace wam::io::gains_format {

inline constexpr const char* kind = "wam-separability gains";  // the root attribute 'format'
inline constexpr int version = 1;                              // the root attribute 'format_version'

namespace names {
inline constexpr const char* format = "format";                  // root attribute, string: kind
inline constexpr const char* format_version = "format_version";  // root attribute, integer: version
inline constexpr const char* complete = "complete";              // root attribute, boolean TRUE, written last
inline constexpr const char* basis_file = "basis_file";          // root attribute, string
inline constexpr const char* dynamics_file = "dynamics_file";    // root attribute, string
inline constexpr const char* model = "model";                    // root attribute, string
inline constexpr const char* perturbation = "perturbation";      // root attribute, string
inline constexpr const char* task = "task";                      // root attribute, string
inline constexpr const char* dynamics_source = "dynamics_source";  // root attribute, string
inline constexpr const char* setpoint = "setpoint";              // root attribute, string: "absolute" or "nominal"
inline constexpr const char* control = "control";                // root attribute, string: "subspace" or "dynamics"
inline constexpr const char* layers = "layers";                  // dataset [L + 1], integer
inline constexpr const char* timesteps = "timesteps";            // dataset [T], float
inline constexpr const char* r = "r";                            // dataset [H], float
inline constexpr const char* chunks = "chunks";                  // dataset [H], integer
inline constexpr const char* K = "K";                            // dataset [T, H, L, d_u, d_z]
inline constexpr const char* vz = "vz";                          // dataset [T, L + 1, d_z]
inline constexpr const char* ez_norm = "ez_norm";                // dataset [T, L + 1]
inline constexpr const char* beta_target = "beta_target";        // dataset [T, L + 1]
inline constexpr const char* beta_nominal = "beta_nominal";      // optional dataset [T, L + 1]
inline constexpr const char* basis_path = "basis_path";          // dataset [T x (L + 1)], string, row-major [t][stage]
inline constexpr const char* feature_cost = "feature_cost";      // dataset [T, H]
inline constexpr const char* gain_norm = "gain_norm";            // dataset [T, H, L]
inline constexpr const char* spectral_radius = "spectral_radius";  // dataset [T, H, L]
inline constexpr const char* open_loop_spectral_radius = "open_loop_spectral_radius";  // dataset [T, L]
}  // namespace names

}  // namespace wam::io::gains_format
