#include "cli/rank_inputs.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <fstream>

#include "cli/rank_output.hpp"
#include "io/fnv1a.hpp"
#include "io/printable_text.hpp"
#include "wamsep/error.hpp"

namespace wam::cli {
namespace {

constexpr std::uint64_t kEdgeBytes = 1 << 20;  // the first and the last MiB: superblock, headers, indexes
constexpr int kSampledBlocks = 64;
constexpr std::uint64_t kBlockBytes = 4096;

// FNV-1a of the file's first and last kEdgeBytes and of kSampledBlocks blocks spread between.
std::string sampled_digest(const std::string& path, std::uint64_t size) {
  std::ifstream in(path, std::ios::binary);
  std::uint64_t state = io::kFnv1aOffset;
  std::vector<char> buffer;
  auto mix = [&](std::uint64_t offset, std::uint64_t bytes) {
    if (offset >= size) return;
    bytes = std::min(bytes, size - offset);
    buffer.resize(bytes);
    in.seekg(static_cast<std::streamoff>(offset));
    in.read(buffer.data(), static_cast<std::streamsize>(bytes));
    for (std::streamsize i = 0; i < in.gcount(); ++i) io::fnv1a_mix(state, static_cast<unsigned char>(buffer[static_cast<std::size_t>(i)]));
    in.clear();
  };
  mix(0, kEdgeBytes);
  for (int b = 1; b <= kSampledBlocks; ++b) mix(size / (kSampledBlocks + 1) * static_cast<std::uint64_t>(b), kBlockBytes);
  if (size > kEdgeBytes) mix(size - kEdgeBytes, kEdgeBytes);
  return io::digest_text(state);
}

}  // namespace

std::string input_fingerprint(const io::DumpSet& dumps, std::size_t index) {
  const auto& file = dumps.files()[index];
  std::string text = fmt::format("{} bytes, model '{}', D = {}, layers [{}], timesteps [{}]", file.size_on_disk, file.model, file.dim,
                                 fmt::join(file.layers, ", "), fmt::join(file.timesteps, ", "));
  for (const auto& entry : dumps.entries())
    if (entry.file_index == index)
      text += fmt::format("; {}/{}: {} + {} samples x {} rows", entry.perturbation, entry.task, entry.n_pos, entry.n_neg,
                          entry.rows_per_sample);
  return text + "; digest " + sampled_digest(file.path, file.size_on_disk);
}

void check_inputs_agree_across_ranks(const io::DumpSet& dumps) {
  const auto* split = job_split();
  if (!split || split->ranks() < 2) return;
  const auto& files = dumps.files();
  std::vector<std::string> mine;
  std::string packed;
  for (std::size_t i = 0; i < files.size(); ++i) {
    mine.push_back(input_fingerprint(dumps, i));
    packed += mine.back() + '\n';
  }
  const auto all = split->all_gather(packed);  // every rank, every file: the same verdict everywhere
  for (std::size_t r = 1; r < all.size(); ++r) {
    if (all[r] == all[0]) continue;
    std::size_t at0 = 0, at = 0;
    for (std::size_t i = 0; i < files.size(); ++i) {
      const auto end0 = all[0].find('\n', at0), end = all[r].find('\n', at);
      const std::string zero = all[0].substr(at0, end0 - at0), theirs = at < all[r].size() ? all[r].substr(at, end - at) : "";
      if (zero != theirs) {
        // The first part that differs ("12035 bytes", "camera/task_0: 8 + 8 samples x 0 rows", "digest ...").
        std::size_t from = 0;
        while (from < zero.size() && from < theirs.size() && zero[from] == theirs[from]) ++from;
        from = zero.rfind("; ", from) == std::string::npos ? 0 : zero.rfind("; ", from) + 2;
        auto part = [&](const std::string& text) { return text.substr(from, text.find("; ", from) - from); };
        throw InputError(io::printable(fmt::format("{}: differs between the ranks of the MPI job: rank 0 sees {}, rank {} sees {}; "
                                                   "give every rank the same file",
                                                   files[i].path, part(zero), r, part(theirs))));
      }
      at0 = end0 + 1, at = end == std::string::npos ? all[r].size() : end + 1;
    }
    throw InputError(fmt::format("the input files differ between rank 0 and rank {} of the MPI job", r));
  }
}

}  // namespace wam::cli
