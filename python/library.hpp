#pragma once
// The library headers the binding uses, in one place: the public API (include/wamsep/) and the
// analysis helpers the CLI's tables are made with, so the binding's columns are the CLI's.
#include "analysis/pairing.hpp"              // contrast_pairs, pairing_name: the CLI's pairing rule
#include "analysis/random_stream.hpp"        // stream_key: how the sweeps seed a task set's permutations
#include "analysis/significance.hpp"         // benjamini_hochberg, kDefaultAlpha
#include "analysis/sweep_table.hpp"          // sweep_table, summary_table, sweep_point_arrays
#include "analysis/sweep_warnings.hpp"       // sweep_warnings
#include "wamsep/dump_reader.hpp"            // DumpSet
#include "wamsep/error.hpp"                  // InputError, ParameterError
#include "wamsep/metric_sweep.hpp"           // SweepSelection, TaskGroup, TaskSet, run_metric_sweep
#include "wamsep/pairwise.hpp"               // run_pairwise, PairwiseMatrix
#include "wamsep/separability_metric.hpp"    // MetricOptions, measure_separability, kDefault*
#include "wamsep/subspace_basis.hpp"         // BasisOptions, plan_basis_jobs, compute_subspace_basis
