#pragma once
// Option spellings that were renamed (README.md, "Selecting what to analyse"): still accepted, with
// one warning line on stderr each, and absent from --help.
#include <string>
#include <vector>

namespace wam::cli {

struct RenamedOption {
  const char* commands;  // the commands that had it, space-separated
  const char* old_spelling;
  const char* current;
};

// --perturbation (a list) is --perturbations, as in synth; synth's counts --tasks, --layers and
// --timesteps are --n-tasks, --n-layers and --n-timesteps (the other commands' --tasks, --layers
// and --timesteps select names and values); -C and -k are short options only.
inline constexpr RenamedOption kRenamedOptions[] = {
    {"separability pairwise groups predict analyze basis", "--perturbation", "--perturbations"},
    {"separability pairwise groups predict analyze", "--C", "-C"},
    {"basis", "--k", "-k"},
    {"synth", "--tasks", "--n-tasks"},
    {"synth", "--layers", "--n-layers"},
    {"synth", "--timesteps", "--n-timesteps"},
};

// `args` of `command` with every old spelling (before a "--" that ends the options) replaced by
// its current one, "--old=value" included; prints one warning per old spelling used.
std::vector<std::string> replace_renamed_options(const std::string& command, const std::vector<std::string>& args);

}  // namespace wam::cli
