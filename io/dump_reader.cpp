#include "wamsep/dump_reader.hpp"

#include <Eigen/Core>
#include <cmath>
#include <fmt/format.h>

#include "io/dump_state.hpp"
#include "io/float16_read.hpp"
#include "wamsep/error.hpp"
#include "io/printable_text.hpp"
#include "io/read_trace.hpp"

namespace wam::io {

DumpSet::DumpSet(std::unique_ptr<State> state) : state_(std::move(state)) {}
DumpSet::DumpSet(DumpSet&&) noexcept = default;
DumpSet& DumpSet::operator=(DumpSet&&) noexcept = default;
DumpSet::~DumpSet() = default;

DumpSet DumpSet::open_collecting(const std::vector<std::string>& paths, std::vector<std::string>& problems) {
  silence_hdf5_errors();
  auto state = std::make_unique<State>();
  const std::size_t first = problems.size();
  for (const auto& path : paths) load_dump_file(path, *state, problems);
  check_files_agree(*state, problems);
  make_printable(problems, first);
  return DumpSet(std::move(state));
}

void make_printable(std::vector<std::string>& problems, std::size_t first) {
  for (std::size_t i = first; i < problems.size(); ++i) problems[i] = printable(problems[i]);
}

DumpSet DumpSet::open(const std::vector<std::string>& paths) {
  if (paths.empty()) throw InputError("no dump file given; expected one or more .h5 activation dumps");
  std::vector<std::string> problems;
  DumpSet set = open_collecting(paths, problems);
  if (!problems.empty()) {
    std::string message = problems.front();
    if (problems.size() > 1)
      message += fmt::format(" (and {} more problem{}; 'wam-separability inspect' lists them all)", problems.size() - 1,
                             problems.size() > 2 ? "s" : "");
    throw InputError(message);
  }
  if (set.entries().empty()) throw InputError(fmt::format("{}: no tasks found in the dump", paths.front()));
  return set;
}

const std::vector<FileInfo>& DumpSet::files() const { return state_->files; }
const std::vector<TaskEntry>& DumpSet::entries() const { return state_->entries; }

namespace {

void read_hyperslab(hid_t dataset, const std::vector<hsize_t>& start, const std::vector<hsize_t>& count, float* out,
                    const std::string& file, const std::string& object, hid_t half_type = H5I_INVALID_HID) {
  silence_hdf5_errors();  // the reading thread may be one of the caller's (a prefetch)
  Hdf5Handle file_space(H5Dget_space(dataset));
  // A memory space of the selection's own shape keeps HDF5 on its fast contiguous-copy path.
  Hdf5Handle memory_space(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr));
  if (!file_space || !memory_space ||
      H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr) < 0 ||
      H5Sget_select_npoints(file_space.get()) != H5Sget_select_npoints(memory_space.get()))
    throw InputError(fmt::format("{}: {}: cannot select the slab (corrupt file?)", file, object));
  // float16 (half_type given): read as halves and widened by us, a block at a time (io/float16_read.hpp).
  const bool ok = half_type >= 0 ? read_float16_hyperslab(dataset, file_space.get(), half_type, start, count, out)
                                 : H5Dread(dataset, H5T_NATIVE_FLOAT, memory_space.get(), file_space.get(), H5P_DEFAULT, out) >= 0;
  if (!ok) throw InputError(fmt::format("{}: {}: read failed (corrupt or truncated data)", file, object));
}

std::string non_finite_message(const float* values, std::int64_t samples, std::int64_t per_sample,
                               const std::string& file, const std::string& object, std::int64_t first_sample, int layer,
                               double timestep) {
  for (std::int64_t i = 0; i < samples * per_sample; ++i)
    if (!std::isfinite(values[i]))
      return fmt::format("{}: {}: non-finite value ({}) at sample {}, layer {}, timestep {}; expected finite activations",
                         file, object, std::isnan(values[i]) ? "NaN" : "Inf", first_sample + i / per_sample, layer,
                         timestep);
  return {};
}

void require_finite(const float* values, std::int64_t samples, std::int64_t per_sample, const std::string& file,
                    const std::string& object, std::int64_t first_sample, int layer, double timestep) {
  const Eigen::Map<const Eigen::ArrayXf> all(values, samples * per_sample);
  if (all.allFinite()) return;
  throw InputError(non_finite_message(values, samples, per_sample, file, object, first_sample, layer, timestep));
}

// Scanning mode for scan_values: counts non-finite values instead of stopping at the first.
struct NonFiniteTally {
  std::int64_t count = 0;
  std::string first;  // the message naming the first one
};
thread_local NonFiniteTally* tally = nullptr;

void check_or_tally(const float* values, std::int64_t samples, std::int64_t per_sample, const std::string& file,
                    const std::string& object, std::int64_t first_sample, int layer, double timestep) {
  if (!tally) return require_finite(values, samples, per_sample, file, object, first_sample, layer, timestep);
  const Eigen::Map<const Eigen::ArrayXf> all(values, samples * per_sample);
  if (all.allFinite()) return;
  if (tally->count == 0)
    tally->first = non_finite_message(values, samples, per_sample, file, object, first_sample, layer, timestep);
  tally->count += (!all.isFinite()).count();
}

}  // namespace

void DumpSet::read_pooled(std::size_t entry_index, Side side, int layer_position, int timestep_position, float* out,
                          FiniteCheck check) const {
  const auto& entry = state_->entries.at(entry_index);
  const auto& file = state_->files[entry.file_index];
  const auto& open = state_->datasets[entry_index];
  const std::int64_t n = side == Side::pos ? entry.n_pos : entry.n_neg;
  const std::string& object = side == Side::pos ? entry.pos.path : entry.neg.path;
  read_hyperslab(side == Side::pos ? open.pos.get() : open.neg.get(),
                 {0, static_cast<hsize_t>(layer_position), static_cast<hsize_t>(timestep_position), 0},
                 {static_cast<hsize_t>(n), 1, 1, static_cast<hsize_t>(entry.dim)}, out, file.path, object,
                 open.float16 ? state_->float16_type.get() : H5I_INVALID_HID);
  if (check == FiniteCheck::now)
    check_or_tally(out, n, entry.dim, file.path, object, 0, file.layers.at(layer_position),
                   file.timesteps.at(timestep_position));
}

void DumpSet::require_finite_pooled(std::size_t entry_index, Side side, int layer_position, int timestep_position,
                                    const float* values) const {
  const auto& entry = state_->entries.at(entry_index);
  const auto& file = state_->files[entry.file_index];
  require_finite(values, side == Side::pos ? entry.n_pos : entry.n_neg, entry.dim, file.path,
                 side == Side::pos ? entry.pos.path : entry.neg.path, 0, file.layers.at(layer_position),
                 file.timesteps.at(timestep_position));
}

std::vector<std::int64_t> DumpSet::non_finite_samples(std::size_t entry_index, Side side,
                                                      const std::vector<int>& layer_positions,
                                                      const std::vector<int>& timestep_positions) const {
  const auto& entry = state_->entries.at(entry_index);
  const std::int64_t n = side == Side::pos ? entry.n_pos : entry.n_neg;
  std::vector<float> slab(static_cast<std::size_t>(n * entry.dim));
  std::vector<bool> bad(static_cast<std::size_t>(n), false);
  for (int l : layer_positions)
    for (int t : timestep_positions) {
      read_pooled(entry_index, side, l, t, slab.data(), FiniteCheck::deferred);
      const Eigen::Map<const Eigen::ArrayXXf> samples(slab.data(), entry.dim, n);  // one column per sample
      for (std::int64_t i = 0; i < n; ++i)
        if (!bad[static_cast<std::size_t>(i)] && !samples.col(i).allFinite()) bad[static_cast<std::size_t>(i)] = true;
    }
  std::vector<std::int64_t> samples;
  for (std::int64_t i = 0; i < n; ++i)
    if (bad[static_cast<std::size_t>(i)]) samples.push_back(i);
  return samples;
}

void DumpSet::read_rows(std::size_t entry_index, Side side, std::int64_t first_sample, std::int64_t count,
                        int layer_position, int timestep_position, float* out, FiniteCheck check) const {
  const auto& entry = state_->entries.at(entry_index);
  const auto& file = state_->files[entry.file_index];
  const auto& open = state_->datasets[entry_index];
  const std::string object = entry.group_path + "/" + (side == Side::pos ? names::pos_rows : names::neg_rows);
  if (entry.rows_per_sample == 0) throw InputError(fmt::format("{}: {}: missing dataset (no unpooled rows)", file.path, object));
  read_hyperslab(side == Side::pos ? open.pos_rows.get() : open.neg_rows.get(),
                 {static_cast<hsize_t>(first_sample), static_cast<hsize_t>(layer_position),
                  static_cast<hsize_t>(timestep_position), 0, 0},
                 {static_cast<hsize_t>(count), 1, 1, static_cast<hsize_t>(entry.rows_per_sample),
                  static_cast<hsize_t>(entry.dim)},
                 out, file.path, object, open.float16_rows ? state_->float16_type.get() : H5I_INVALID_HID);
  if (check == FiniteCheck::now)
    check_or_tally(out, count, entry.rows_per_sample * entry.dim, file.path, object, first_sample,
                   file.layers.at(layer_position), file.timesteps.at(timestep_position));
}

std::vector<std::string> DumpSet::scan_values(std::size_t entry_index) const {
  std::vector<std::string> problems;
  const auto& entry = state_->entries.at(entry_index);
  const auto& file = state_->files[entry.file_index];
  const auto L = static_cast<int>(file.layers.size()), T = static_cast<int>(file.timesteps.size());
  std::vector<float> buffer(static_cast<std::size_t>(std::max(entry.n_pos, entry.n_neg) *
                                                     std::max<std::int64_t>(1, entry.rows_per_sample) * entry.dim));
  auto attempt = [&](auto&& read) {
    try {
      read();
    } catch (const InputError& error) {
      problems.emplace_back(error.what());
      return false;
    }
    return true;
  };
  // Every dataset is read to the end (or its first read failure); its non-finite values are
  // reported as one problem: the first one's place and how many there are in the dataset.
  NonFiniteTally counted;
  auto report = [&] {
    if (counted.count > 0)
      problems.push_back(fmt::format("{} ({} non-finite value{} in this dataset)", counted.first, counted.count,
                                     counted.count == 1 ? "" : "s"));
    counted = {};
  };
  tally = &counted;
  struct Reset { ~Reset() { tally = nullptr; } } reset;
  for (Side side : {Side::pos, Side::neg}) {
    // Each read is traced (io/read_trace.hpp): inspect --deep names the object and sees progress.
    const std::string& pooled_object = side == Side::pos ? entry.pos.path : entry.neg.path;
    const std::string rows_object = entry.group_path + "/" + (side == Side::pos ? names::pos_rows : names::neg_rows);
    bool ok = true;
    for (int l = 0; l < L && ok; ++l)
      for (int t = 0; t < T && ok; ++t)
        ok = attempt([&] { trace_read(file.path, pooled_object), read_pooled(entry_index, side, l, t, buffer.data()); });
    report();
    if (entry.rows_per_sample == 0) continue;
    const std::int64_t n = side == Side::pos ? entry.n_pos : entry.n_neg;
    ok = true;
    for (int l = 0; l < L && ok; ++l)
      for (int t = 0; t < T && ok; ++t)
        for (std::int64_t s = 0; s < n && ok; ++s)
          ok = attempt([&] { trace_read(file.path, rows_object), read_rows(entry_index, side, s, 1, l, t, buffer.data()); });
    report();
  }
  make_printable(problems, 0);
  return problems;
}

}  // namespace wam::io
