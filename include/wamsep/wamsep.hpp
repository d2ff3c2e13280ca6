#pragma once
// The public C++ API of wam-separability (README.md, "C++ library"): the dump reader, the metric
// on arrays, the sweeps, pairwise pooling, grouping, steerability prediction and the subspace basis.
#include "wamsep/dump_reader.hpp"
#include "wamsep/error.hpp"
#include "wamsep/linear_svm.hpp"
#include "wamsep/metric_sweep.hpp"
#include "wamsep/pairwise.hpp"
#include "wamsep/pairwise_grouping.hpp"
#include "wamsep/randomized_svd.hpp"
#include "wamsep/separability_metric.hpp"
#include "wamsep/steerability.hpp"
#include "wamsep/subspace_basis.hpp"
#include "wamsep/task_grouping.hpp"
#include "wamsep/top_directions.hpp"
#include "wamsep/wa_lqr.hpp"
