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
// The prefix a -o value names: the value less one of the command's own suffixes when it ends with
// one (-o out/x.csv is the prefix out/x, writing out/x.csv, out/x.h5, ... rather than x.csv.csv).
std::string output_prefix(const std::string& value, const std::vector<std::string>& suffixes);

void check_output_option(const std::string& value, OutputKind kind, const std::vector<std::string>& suffixes = {""});

}  // namespace wam::cli
