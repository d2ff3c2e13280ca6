#pragma once
// Under MPI every rank opens the input dumps itself (README "MPI"): a rank that sees another file
// under the same name (another copy on another node, a file rewritten meanwhile) would compute
// from other numbers and send results that do not fit rank 0's (exit 3, "truncated bytes").
// So, before any work, the ranks exchange a fingerprint of each input (its size, what the reader
// found in it, a digest of its first and last MiB and of 64 blocks between) and every rank
// compares them with rank 0's: InputError (exit 1) naming the first file that differs and the
// first rank that sees it otherwise. Nothing is exchanged outside an MPI job of two or more ranks.
#include <string>
#include <vector>

#include "wamsep/dump_reader.hpp"

namespace wam::cli {

void check_inputs_agree_across_ranks(const io::DumpSet& dumps);

// The fingerprint of file `index` of `dumps` (exposed for the tests).
std::string input_fingerprint(const io::DumpSet& dumps, std::size_t index);

}  // namespace wam::cli
