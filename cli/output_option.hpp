#pragma once
// The checks on -o made before anything runs (UsageError, exit 2, one line): what -o names must
// be usable for the command's outputs, so that a long run does not end in an error, or in files
// somewhere unexpected (-o DIR/ writing DIR/.csv, -o /dev/null writing /dev/null.csv).
#include <string>
#include <vector>

namespace wam::cli {

enum class OutputKind {
  prefix,  // OUT: the files are OUT + each suffix (separability, pairwise, groups, predict)
  file,    // OUT.h5 itself (basis, synth)
  folder,  // DIR, created if missing (analyze)
};

// Refuses an empty value; for a prefix or file, a value naming a folder ("DIR/", ".", "..") or
// landing in a folder that is missing or not writable; and any output path (or the prefix itself)
// that exists and is not a regular file (a device, a FIFO, a socket; a folder for the outputs).
// For a folder, a value that exists and is not a folder.
void check_output_option(const std::string& value, OutputKind kind, const std::vector<std::string>& suffixes = {""});

}  // namespace wam::cli
