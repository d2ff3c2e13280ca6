#pragma once
// The reach table, the CSV of steers replayed on the model that `predict --reach` and `analyze
// --reach` read (docs/method.md, "Reach: the verdict with the model at hand"): its column names, in
// their order, in one place. Read by cli/reach_input.cpp, written by python/wamsep/reach_table.py
// (write_reach_table) through python/wamsep/_formats.py, which python/format_names.cmake generates
// from this header (keep each name on one line as below).
namespace wam::io::reach_format {

namespace names {
inline constexpr const char* model = "model";
inline constexpr const char* perturbation = "perturbation";
inline constexpr const char* source_task = "source_task";  // whose vector steered
inline constexpr const char* task = "task";                // whose inputs were steered
inline constexpr const char* layer = "layer";
inline constexpr const char* timesteps = "timesteps";  // "all" or values joined by ';'
inline constexpr const char* gamma = "gamma";
inline constexpr const char* pairs = "pairs";
inline constexpr const char* reach = "reach";
inline constexpr const char* reach_low = "reach_low";
inline constexpr const char* reach_high = "reach_high";
inline constexpr const char* clean_change = "clean_change";
inline constexpr const char* clean_change_low = "clean_change_low";
inline constexpr const char* clean_change_high = "clean_change_high";
// Optional (tables written before it have none): the mean action error per pair. 0: the perturbed
// inputs gave the clean actions (the perturbation changed the state, not what the model reads), and
// the six reach and clean change columns are empty (their ratios have no error to divide by).
inline constexpr const char* action_error = "action_error";
}  // namespace names

}  // namespace wam::io::reach_format
