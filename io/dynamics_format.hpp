#pragma once
// The dynamics file (docs/dynamics-format.md is the reference; keep the two in step): the names of
// its objects, in one place. Written by analysis/dynamics_file.cpp (dynamics_document, the
// `dynamics` command) and by python/wamsep/dynamics.py (write_dynamics), read by
// analysis/dynamics_file.cpp (read_latent_dynamics: `lqr`, `overlap`). Python sees them through
// python/wamsep/_formats.py, which python/format_names.cmake generates from this header (keep each
// name on one line as below).
namespace wam::io::dynamics_format {

inline constexpr const char* kind = "wam-separability dynamics";  // the root attribute 'format'
inline constexpr int version = 1;                                 // the root attribute 'format_version'

namespace names {
inline constexpr const char* format = "format";                  // root attribute, string: kind
inline constexpr const char* format_version = "format_version";  // root attribute, integer: version
inline constexpr const char* complete = "complete";              // root attribute, boolean TRUE, written last
inline constexpr const char* model = "model";                    // root attribute, string
inline constexpr const char* perturbation = "perturbation";      // root attribute, string
inline constexpr const char* task = "task";                      // root attribute, string: the bases' task label
inline constexpr const char* source = "source";                  // root attribute, string: "least-squares", "jvp"
inline constexpr const char* samples = "samples";                // root attribute, integer (least squares: per fit)
inline constexpr const char* inputs = "inputs";                  // root attribute, integer (optional)
inline constexpr const char* layers = "layers";                  // dataset [L + 1], integer
inline constexpr const char* timesteps = "timesteps";            // dataset [T], float
inline constexpr const char* A = "A";                            // dataset [T, L, d_z, d_z]
inline constexpr const char* B = "B";                            // optional dataset [T, L, d_z, d_u]
inline constexpr const char* z_nominal = "z_nominal";            // optional dataset [T, L + 1, d_z]
inline constexpr const char* A_inputs = "A_inputs";              // optional dataset [N, T, L, d_z, d_z]
inline constexpr const char* description = "description";        // attribute of A_inputs, string
inline constexpr const char* linearity = "linearity";            // optional group
inline constexpr const char* linearity_cosine = "cosine";        // /linearity dataset [T, L]
inline constexpr const char* linearity_ratio = "magnitude_ratio";  // /linearity dataset [T, L]
inline constexpr const char* linearity_scale = "scale";          // /linearity attribute, float
inline constexpr const char* fit = "fit";                        // group (least squares)
inline constexpr const char* fit_timesteps = "timesteps";        // /fit dataset [T]: the rows' labels
inline constexpr const char* fit_maps = "maps";                  // /fit dataset [L], string: the columns' labels
inline constexpr const char* fit_r2 = "r2";                      // /fit dataset [T, L]
inline constexpr const char* fit_r2_loo = "r2_loo";              // /fit dataset [T, L]
inline constexpr const char* fit_residual = "residual";          // /fit dataset [T, L]
inline constexpr const char* fit_rank = "rank";                  // /fit dataset [T, L], integer
inline constexpr const char* fit_samples = "samples";            // /fit dataset [T, L], integer
}  // namespace names

}  // namespace wam::io::dynamics_format
