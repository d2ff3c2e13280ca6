#include "analysis/dynamics_file.hpp"

#include <fmt/format.h>
#include <optional>

#include "analysis/dump_dynamics.hpp"
#include "analysis/result_file_checks.hpp"
#include "io/dynamics_format.hpp"
#include "io/printable_text.hpp"

namespace wam::analysis {

namespace names = io::dynamics_format::names;

namespace {

// Each stage's layer once, each timestep once (within the relative 1e-6 of the matching).
void check_distinct_axes(const LatentDynamics& d) {
  for (std::size_t i = 0; i < d.layers.size(); ++i)
    for (std::size_t j = i + 1; j < d.layers.size(); ++j)
      if (d.layers[i] == d.layers[j])
        throw file_error(d.path, root_object(names::layers),
                         fmt::format("names layer {} twice (stages {} and {}); expected L + 1 distinct layers", d.layers[i], i, j));
  for (std::size_t i = 0; i < d.timesteps.size(); ++i)
    for (std::size_t j = i + 1; j < d.timesteps.size(); ++j)
      if (same_timestep(d.timesteps[i], d.timesteps[j]))
        throw file_error(d.path, root_object(names::timesteps), fmt::format("holds timestep {} twice (positions {} and {}); expected T distinct timesteps",
                                                                           io::format_number(d.timesteps[i]), i, j));
}

// The root attributes: format and version, complete, the labels.
void read_header(const io::Hdf5Reader& file, LatentDynamics& d) {
  const auto format = file.string_attribute("/", names::format);
  if (format != io::dynamics_format::kind)
    throw file_error(d.path, "/", fmt::format("attribute '{}' is not '{}': not a dynamics file (docs/dynamics-format.md)", names::format,
                                              io::dynamics_format::kind));
  const auto version = file.number_attribute("/", names::format_version);
  if (version != static_cast<double>(io::dynamics_format::version))
    throw file_error(d.path, "/", fmt::format("attribute '{}' is not {}", names::format_version, io::dynamics_format::version));
  check_complete(file, false, "dynamics file");
  d.model = file.string_attribute("/", names::model).value_or("");
  d.perturbation = file.string_attribute("/", names::perturbation).value_or("");
  d.task = file.string_attribute("/", names::task).value_or("");
  d.source = file.string_attribute("/", names::source).value_or("");
}

void read_axes(const io::Hdf5Reader& file, LatentDynamics& d) {
  d.layers = layer_indices(file.numbers(root_object(names::layers)), d.path, root_object(names::layers), 2, "L + 1 >= 2 layer indices");
  const auto timesteps = file.numbers(root_object(names::timesteps));
  if (timesteps.shape.size() != 1 || timesteps.shape[0] < 1)
    throw file_error(d.path, root_object(names::timesteps), fmt::format("is {}; expected T >= 1 timesteps", shape_text(timesteps.shape)));
  check_finite(timesteps, d.path, root_object(names::timesteps));
  d.timesteps = timesteps.values;
  check_distinct_axes(d);
}

// maps [leading..., T, L, rows, cols] of `array` (count: the product of the leading dimensions) as
// [n][t][l] matrices.
std::vector<std::vector<std::vector<Eigen::MatrixXd>>> maps_of(const io::NumericArray& array, std::size_t count, std::size_t T,
                                                               std::size_t L, Eigen::Index rows, Eigen::Index cols) {
  const auto block = static_cast<std::size_t>(rows * cols);
  std::vector<std::vector<std::vector<Eigen::MatrixXd>>> maps(count, std::vector<std::vector<Eigen::MatrixXd>>(T));
  for (std::size_t n = 0; n < count; ++n)
    for (std::size_t t = 0; t < T; ++t)
      for (std::size_t l = 0; l < L; ++l) maps[n][t].push_back(matrix_at(array.values, ((n * T + t) * L + l) * block, rows, cols));
  return maps;
}

// The dataset `name` when it exists and passes `fits` (its shape), finite; InputError saying
// `expected` otherwise. nullopt when absent.
template <class Fits>
std::optional<io::NumericArray> optional_dataset(const io::Hdf5Reader& file, const char* name, Fits fits, const std::string& expected) {
  const std::string object = root_object(name);
  if (!file.exists(object)) return std::nullopt;
  auto array = file.numbers(object);
  if (!fits(array.shape)) throw file_error(file.path(), object, fmt::format("is {}; expected {}", shape_text(array.shape), expected));
  check_finite(array, file.path(), object);
  return array;
}

void read_maps(const io::Hdf5Reader& file, LatentDynamics& d) {
  const std::uint64_t T = d.timesteps.size(), L = d.layers.size() - 1;
  const auto A = file.numbers(root_object(names::A));
  if (A.shape.size() != 4 || A.shape[0] != T || A.shape[1] != L || A.shape[2] != A.shape[3] || A.shape[2] < 1)
    throw file_error(d.path, root_object(names::A),
                     fmt::format("is {}; expected T x L x d_z x d_z = {} x {} x d_z x d_z", shape_text(A.shape), T, L));
  check_finite(A, d.path, root_object(names::A));
  const std::uint64_t k = A.shape[2];
  d.dz = d.du = static_cast<Eigen::Index>(k);
  d.A = std::move(maps_of(A, 1, T, L, d.dz, d.dz).front());
  using Shape = std::vector<std::uint64_t>;
  const auto with_controls = [&](const Shape& s) { return s.size() == 4 && s[0] == T && s[1] == L && s[2] == k && s[3] >= 1; };
  const auto B = optional_dataset(file, names::B, with_controls, fmt::format("T x L x d_z x d_u = {} x {} x {} x d_u", T, L, d.dz));
  if (B) {
    d.du = static_cast<Eigen::Index>(B->shape[3]);
    d.B = std::move(maps_of(*B, 1, T, L, d.dz, d.du).front());
  }
  const auto z = optional_dataset(file, names::z_nominal, [&](const Shape& s) { return s == Shape{T, L + 1, k}; },
                                  fmt::format("T x (L + 1) x d_z = {} x {} x {}", T, L + 1, d.dz));
  if (z) {
    const auto columns = maps_of(*z, 1, T, L + 1, d.dz, 1);
    for (const auto& stages : columns.front()) {
      d.z_nominal.emplace_back();
      for (const auto& column : stages) d.z_nominal.back().push_back(column.col(0));
    }
  }
  const auto per_input = [&](const Shape& s) { return s.size() == 5 && s[0] >= 1 && Shape(s.begin() + 1, s.end()) == Shape{T, L, k, k}; };
  const auto inputs = optional_dataset(file, names::A_inputs, per_input, fmt::format("N x T x L x d_z x d_z = N x {} x {} x {} x {}", T, L, d.dz, d.dz));
  if (inputs) d.A_inputs = maps_of(*inputs, inputs->shape[0], T, L, d.dz, d.dz);
}

}  // namespace

LatentDynamics read_latent_dynamics(const std::string& path) {
  const io::Hdf5Reader file(path, "a dynamics file (docs/dynamics-format.md)");
  LatentDynamics d;
  d.path = path;
  read_header(file, d);
  read_axes(file, d);
  read_maps(file, d);
  return d;
}

std::string map_label(int from, int to) { return fmt::format("{}->{}", from, to); }

namespace {

void add_fit(io::Hdf5Document& document, const DumpDynamics& fit) {
  const LatentDynamics& d = fit.dynamics;
  const std::uint64_t T = d.timesteps.size(), L = d.layers.size() - 1;
  std::vector<double> r2, r2_loo, residual;
  std::vector<std::int64_t> rank, samples;
  for (std::uint64_t t = 0; t < T; ++t)
    for (std::uint64_t l = 0; l < L; ++l) {
      const LinearMapFit& f = fit.fits[t][l];
      r2.push_back(f.r2);
      r2_loo.push_back(f.r2_loo);
      residual.push_back(f.residual);
      rank.push_back(static_cast<std::int64_t>(f.rank));
      samples.push_back(f.samples);
    }
  const std::string group = root_object(names::fit);
  document.group(group);
  std::vector<std::string> maps;
  for (std::uint64_t l = 0; l < L; ++l) maps.push_back(map_label(d.layers[l], d.layers[l + 1]));
  document.dataset(group, names::fit_timesteps, {T}, d.timesteps, "the timestep of each row of the fit's tables");
  document.dataset(group, names::fit_maps, {L}, std::move(maps), "the layers each map goes between (stage l -> stage l + 1)");
  const std::vector<std::string> axes = {names::fit_timesteps, names::fit_maps};
  document.dataset(group, names::fit_r2, {T, L}, std::move(r2),
                   "centred R^2 of the fit: 1 - |dz_{l+1} - A~ dz_l|^2 / sum |dz_{l+1} - mean|^2 over the samples", axes);
  document.dataset(group, names::fit_r2_loo, {T, L}, std::move(r2_loo),
                   "leave-one-out R^2: the same with each residual e_i / (1 - h_ii) (-inf: a sample alone fixes a direction)", axes);
  document.dataset(group, names::fit_residual, {T, L}, std::move(residual), "relative residual |dz_{l+1} - A~ dz_l|_F / |dz_{l+1}|_F", axes);
  document.dataset(group, names::fit_rank, {T, L}, std::move(rank), "numerical rank of the stage-l samples dz_l (d_z: every direction seen)", axes);
  document.dataset(group, names::fit_samples, {T, L}, std::move(samples), "samples behind each fit (d_z unknowns per row of A~)", axes);
}

}  // namespace

io::Hdf5Document dynamics_document(const DumpDynamics& fit, const io::Metadata& metadata) {
  const LatentDynamics& d = fit.dynamics;
  io::Hdf5Document document;
  for (const auto& [key, value] : metadata) document.attribute("/", key, value);
  document.attribute("/", names::format, std::string(io::dynamics_format::kind));
  document.attribute("/", names::format_version, std::int64_t{io::dynamics_format::version});
  document.attribute("/", names::model, d.model);
  document.attribute("/", names::perturbation, d.perturbation);
  document.attribute("/", names::task, d.task);
  document.attribute("/", names::source, d.source);
  document.attribute("/", names::samples, fit.samples);
  const std::uint64_t T = d.timesteps.size(), L = d.layers.size() - 1, k = static_cast<std::uint64_t>(d.dz);
  document.dataset("/", names::layers, {L + 1}, std::vector<std::int64_t>(d.layers.begin(), d.layers.end()),
                   "the stages' layer indices (stage l is the output of block layers[l])");
  document.dataset("/", names::timesteps, {T}, d.timesteps, "the denoising timesteps, as in the dump");
  std::vector<double> A, z;
  for (std::uint64_t t = 0; t < T; ++t) {
    for (const Eigen::MatrixXd& a : d.A[t])
      for (Eigen::Index i = 0; i < a.rows(); ++i)
        for (Eigen::Index j = 0; j < a.cols(); ++j) A.push_back(a(i, j));
    for (std::uint64_t s = 0; s <= L; ++s) z.insert(z.end(), d.z_nominal[t][s].data(), d.z_nominal[t][s].data() + k);
  }
  document.dataset("/", names::A, {T, L, k, k}, std::move(A),
                   "A~[t, l]: least-squares map of the latent deviation from stage l to stage l + 1 (A[t, l] @ dz_l ~ dz_{l+1})");
  document.dataset("/", names::z_nominal, {T, L + 1, k}, std::move(z), "V_l' (mean of the clean (pos) samples' pooled activations) per stage");
  add_fit(document, fit);
  return document;
}

}  // namespace wam::analysis
