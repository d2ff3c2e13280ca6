#pragma once
// The library headers the binding uses, in one place: where the public headers move (issue 14,
// item 1), this is the file to change.
#include "analysis/metric_sweep.hpp"         // SweepSelection, TaskGroup, TaskSet, run_metric_sweep
#include "analysis/pairing.hpp"              // contrast_pairs, pairing_name: the CLI's pairing rule
#include "analysis/pairwise.hpp"             // run_pairwise, PairwiseMatrix
#include "analysis/random_stream.hpp"        // stream_key: how the sweeps seed a task set's permutations
#include "analysis/separability_metric.hpp"  // MetricOptions, measure_separability, kDefault*
#include "analysis/significance.hpp"         // benjamini_hochberg, kDefaultAlpha
#include "analysis/subspace_basis.hpp"       // BasisOptions, plan_basis_jobs, compute_subspace_basis
#include "analysis/sweep_table.hpp"          // sweep_table, summary_table, sweep_point_arrays
#include "analysis/sweep_warnings.hpp"       // sweep_warnings
#include "io/dump_reader.hpp"                // DumpSet
#include "io/error.hpp"                      // InputError, UsageError
