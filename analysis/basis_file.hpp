#pragma once
// The basis command's output file (README.md, "basis") as an io::Hdf5Document.
#include <string>
#include <vector>

#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"
#include "wamsep/subspace_basis.hpp"

namespace wam::analysis {

// Root attributes from metadata, /bases/<i> per basis (datasets V, singular_values,
// explained_variance_cumulative, ez, vz, ez_norm, actadd, n_rows, rank, layers, tasks; attributes naming
// the job), then /index with one row per basis. io::write_hdf5_file writes it atomically, with the
// attribute "complete" last.
io::Hdf5Document basis_document(const std::vector<BasisJob>& jobs, const std::vector<SubspaceBasis>& bases,
                                const io::Metadata& metadata);

}  // namespace wam::analysis
