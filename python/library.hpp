#pragma once
// The library headers the binding uses, in one place: the public API (include/wamsep/) and what
// analysis/ and io/ export to the layers above (cmake/WamLayers.cmake).
#include "analysis/contrast_rows.hpp"      // kMaxStreamingBlockRows: the basis command's row blocks
#include "analysis/pairing.hpp"            // contrast_pairs, pairing_name: the CLI's pairing rule
#include "analysis/pairwise_tables.hpp"     // pairwise_matrix_arrays: the matrices' arrays
#include "analysis/random_stream.hpp"      // task_set_key: how the sweeps seed a task set's permutations
#include "analysis/significance.hpp"       // benjamini_hochberg, kDefaultAlpha
#include "analysis/sweep_table.hpp"        // sweep_table, summary_table, sweep_point_arrays
#include "analysis/sweep_warnings.hpp"     // sweep_warnings
#include "io/result_table.hpp"             // ResultTable, Array
#include "wamsep/wamsep.hpp"               // DumpSet, metric, sweeps, pairwise, basis, errors
