#pragma once
// The basis file, the `basis` command's output (README.md, "basis"): the names of its objects, in
// one place. Written by analysis/basis_file.cpp (basis_document) and read there (read_stage_bases)
// and by python/wamsep/bases.py, through python/wamsep/_formats.py, which
// python/format_names.cmake generates from this header (keep each name on one line as below).
namespace wam::io::basis_format {

inline constexpr const char* command_value = "basis";  // the root attribute 'command' of a basis file

namespace names {
inline constexpr const char* command = "command";    // root attribute, string: command_value
inline constexpr const char* complete = "complete";  // root attribute, boolean TRUE, written last
inline constexpr const char* bases = "bases";        // root group: one group /bases/NNNN per basis
inline constexpr const char* index = "index";        // root group: one row per basis, datasets [N]
inline constexpr const char* index_model = "model";                  // /index dataset [N], string
inline constexpr const char* index_perturbation = "perturbation";    // /index dataset [N], string
inline constexpr const char* index_task = "task";                    // /index dataset [N], string: a task or '+'-joined tasks
inline constexpr const char* index_layer_group = "layer_group";      // /index dataset [N], string: "12", "0-9"
inline constexpr const char* index_timestep = "timestep";            // /index dataset [N], float
inline constexpr const char* index_n_rows = "n_rows";                // /index dataset [N], integer
inline constexpr const char* index_rank = "rank";                    // /index dataset [N], integer
inline constexpr const char* index_ez_norm = "ez_norm";              // /index dataset [N], float
inline constexpr const char* index_path = "path";                    // /index dataset [N], string: the basis' group
inline constexpr const char* V = "V";                                // basis dataset [D, k], float32
inline constexpr const char* singular_values = "singular_values";    // basis dataset [k]
inline constexpr const char* explained_variance_cumulative = "explained_variance_cumulative";  // basis dataset [k]
inline constexpr const char* ez = "ez";                              // basis dataset [k]
inline constexpr const char* vz = "vz";                              // basis dataset [k]
inline constexpr const char* ez_norm = "ez_norm";                    // basis dataset, scalar
inline constexpr const char* actadd = "actadd";                      // basis dataset [D]
inline constexpr const char* n_rows = "n_rows";                      // basis dataset, scalar integer
inline constexpr const char* rank = "rank";                          // basis dataset, scalar integer
inline constexpr const char* layers = "layers";                      // basis dataset [layers], integer
inline constexpr const char* tasks = "tasks";                        // basis dataset [tasks], string
inline constexpr const char* model = "model";                        // basis attribute, string
inline constexpr const char* perturbation = "perturbation";          // basis attribute, string
inline constexpr const char* task = "task";                          // basis attribute, string (the task label)
inline constexpr const char* layer_group = "layer_group";            // basis attribute, string
inline constexpr const char* timestep = "timestep";                  // basis attribute, float
inline constexpr const char* total_squared_norm = "total_squared_norm";  // basis attribute, float
inline constexpr const char* passes = "passes";                      // basis attribute, integer
inline constexpr const char* block_rows = "block_rows";              // basis attribute, integer
inline constexpr const char* row_source = "row_source";              // basis attribute, string
}  // namespace names

}  // namespace wam::io::basis_format
