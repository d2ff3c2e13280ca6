// libFuzzer target over the dump reader's open / validate / read path: each input is an HDF5 file
// image, opened from memory through HDF5's core driver (DumpSet::open_image), validated, and every
// value of every task read (scan_values). Built with -DWAM_FUZZ=ON (clang, ASan + UBSan); README.md,
// "Fuzzing", has the commands. The system libhdf5 is not instrumented: ASan sees its heap through
// the malloc / memcpy interceptors only, UBSan not at all.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "wamsep/dump_reader.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // A declared shape must be refused above 16 MiB (the shape-bomb cap), not allocated.
  setenv("WAM_MAX_DATASET_BYTES", "16777216", 1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // A new name per input: HDF5 recognises an open file by its name, and must never hand back
  // another input's file.
  static std::uint64_t count = 0;
  const std::string name = "fuzz-input-" + std::to_string(count++) + ".h5";
  std::vector<std::string> problems;
  const auto dumps = wam::io::DumpSet::open_image(name, data, size, problems);
  for (std::size_t i = 0; i < dumps.entries().size(); ++i) {
    const auto found = dumps.scan_values(i);
    problems.insert(problems.end(), found.begin(), found.end());
  }
  // Our contract: every problem is one non-empty line naming the input.
  for (const auto& problem : problems)
    if (problem.empty() || problem.find('\n') != std::string::npos || problem.find(name) == std::string::npos)
      std::abort();
  return 0;
}
