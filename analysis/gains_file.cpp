#include "analysis/gains_file.hpp"

#include <numeric>

#include "io/gains_format.hpp"

namespace wam::analysis {

namespace names = io::gains_format::names;

io::Metadata gains_metadata(const std::string& basis_file, const LatentDynamics& dynamics, const StageQuery& bases,
                            const WaLqrOptions& options) {
  return {{names::basis_file, basis_file},
          {names::dynamics_file, dynamics.path},
          {names::model, dynamics.model},
          {names::perturbation, bases.perturbation},
          {names::task, bases.task},
          {names::dynamics_source, dynamics.source},
          {"q", options.q},
          {"q_feature", options.q_feature},
          {"q_terminal", options.q_terminal},
          {"r_init", options.schedule.r_init},
          {"r_final", options.schedule.r_final},
          {"tau_r", options.schedule.tau_r},
          {"chunks", std::int64_t{options.schedule.chunks}},
          {"lambda", options.lambda},
          {names::setpoint, std::string(setpoint_name(options.setpoint))},
          {names::control, std::string(control_map_name(options.control))},
          {"stage_cost", "dz_l' Q_l dz_l + du_l' r(tau) I du_l, Q_l = q I + q_feature vz_l vz_l', Q_L = q_terminal Q"},
          {"penalty", "r(tau) = min(r_final, r_init exp(tau / tau_r))"},
          {"controller", "u_l = K_l alpha_l vz_l, alpha_l = beta_target_l - vz_l' z_l, added at stage l + 1 as V_{l+1} u_l"}};
}

namespace {

// The stages' bases: /vz, /ez_norm and /basis_path.
void add_bases(io::Hdf5Document& document, const std::vector<std::vector<StageBasis>>& bases, const WaLqrGains& gains) {
  const std::uint64_t T = gains.T, L = gains.L, dz = static_cast<std::uint64_t>(gains.dz);
  std::vector<double> vz, ez_norm;
  std::vector<std::string> paths;
  for (const auto& stages : bases)
    for (const StageBasis& basis : stages) {
      vz.insert(vz.end(), basis.vz.data(), basis.vz.data() + dz);
      ez_norm.push_back(basis.ez_norm);
      paths.push_back(basis.path);
    }
  document.dataset("/", names::vz, {T, L + 1, dz}, std::move(vz), "feature direction v^z = e^z / |e^z| of each stage's basis");
  document.dataset("/", names::ez_norm, {T, L + 1}, std::move(ez_norm), "|e^z| of each stage's basis", {names::timesteps, names::layers});
  document.dataset("/", names::beta_target, {T, L + 1}, gains.beta_target, "the setpoint beta* of the feature strength v^z' z",
                   {names::timesteps, names::layers});
  if (!gains.beta_nominal.empty())
    document.dataset("/", names::beta_nominal, {T, L + 1}, gains.beta_nominal, "v^z' z of the nominal trajectory (the dynamics file's z_nominal)",
                     {names::timesteps, names::layers});
  document.dataset("/", names::basis_path, {T * (L + 1)}, std::move(paths), "the basis file's group of each (timestep, stage), row-major [t][stage]");
}

}  // namespace

io::Hdf5Document gains_document(const LatentDynamics& dynamics, const std::vector<std::vector<StageBasis>>& bases, const WaLqrGains& gains,
                                const io::Metadata& metadata) {
  io::Hdf5Document document;
  for (const auto& [key, value] : metadata) document.attribute("/", key, value);
  document.attribute("/", names::format, std::string(io::gains_format::kind));
  document.attribute("/", names::format_version, std::int64_t{io::gains_format::version});
  const std::uint64_t T = gains.T, H = gains.H, L = gains.L;
  const auto dz = static_cast<std::uint64_t>(gains.dz), du = static_cast<std::uint64_t>(gains.du);
  document.dataset("/", names::layers, {L + 1}, std::vector<std::int64_t>(dynamics.layers.begin(), dynamics.layers.end()),
                   "the block index of each stage (stage l is the output of block layers[l])");
  document.dataset("/", names::timesteps, {T}, dynamics.timesteps, "the denoising timesteps, as in the dynamics file");
  document.dataset("/", names::r, {H}, gains.penalties, "control penalty r(tau) = min(R_final, R_init exp(tau / tau_R)) per action chunk");
  std::vector<std::int64_t> chunks(H);
  std::iota(chunks.begin(), chunks.end(), std::int64_t{0});
  document.dataset("/", names::chunks, {H}, std::move(chunks), "the action chunk tau of each penalty");
  document.dataset("/", names::K, {T, H, L, du, dz}, gains.K, "feedback gains: u_l = -K delta z_l, applied at stage l + 1 (docs/dynamics-format.md)");
  add_bases(document, bases, gains);
  document.dataset("/", names::feature_cost, {T, H}, gains.feature_cost, "closed-loop cost per unit alpha^2 from the first stage: v^z' P_0 v^z",
                   {names::timesteps, names::chunks});
  document.dataset("/", names::gain_norm, {T, H, L}, gains.gain_norm, "spectral norm of each gain K");
  document.dataset("/", names::spectral_radius, {T, H, L}, gains.radius, "spectral radius of the closed-loop map A - B K");
  document.dataset("/", names::open_loop_spectral_radius, {T, L}, gains.open_radius, "spectral radius of the open-loop map A~");
  return document;
}

}  // namespace wam::analysis
