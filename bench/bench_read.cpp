// Times reading every pooled (layer, timestep) slab of the given dumps into one reused buffer:
// the floor that a separability sweep is measured against (first line: the plain read; second:
// with the reader's scan for non-finite values, which the sweeps leave to their projections).
#include <chrono>
#include <fmt/format.h>
#include <vector>

#include "wamsep/dump_reader.hpp"
#include "wamsep/error.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    fmt::print(stderr, "usage: bench_read FILE... (reads every pooled slab, prints bytes and seconds)\n");
    return 2;
  }
  try {
    const auto start_open = std::chrono::steady_clock::now();
    const auto dumps = wam::io::DumpSet::open(std::vector<std::string>(argv + 1, argv + argc));
    const double open_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_open).count();
    std::size_t largest = 0;
    for (const auto& e : dumps.entries()) largest = std::max<std::size_t>(largest, std::max(e.n_pos, e.n_neg) * e.dim);
    std::vector<float> buffer(largest);
    using Check = wam::io::DumpSet::FiniteCheck;
    for (const Check check : {Check::deferred, Check::now}) {
      double best = 1e30;
      std::uint64_t bytes = 0;
      for (int repeat = 0; repeat < 3; ++repeat) {
        bytes = 0;
        const auto start = std::chrono::steady_clock::now();
        for (std::size_t i = 0; i < dumps.entries().size(); ++i) {
          const auto& e = dumps.entries()[i];
          const auto& file = dumps.file_of(e);
          for (int l = 0; l < static_cast<int>(file.layers.size()); ++l)
            for (int t = 0; t < static_cast<int>(file.timesteps.size()); ++t)
              for (auto side : {wam::io::Side::pos, wam::io::Side::neg}) {
                dumps.read_pooled(i, side, l, t, buffer.data(), check);
                bytes += (side == wam::io::Side::pos ? e.n_pos : e.n_neg) * e.dim * sizeof(float);
              }
        }
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      }
      if (check == Check::deferred)
        fmt::print("open+validate {:.3f} s; read {:.1f} MB of float32 in {:.3f} s (best of 3) = {:.2f} GB/s\n",
                   open_seconds, bytes / 1e6, best, bytes / best / 1e9);
      else
        fmt::print("with the non-finite scan: {:.3f} s = {:.2f} GB/s\n", best, bytes / best / 1e9);
    }
  } catch (const wam::InputError& error) {
    fmt::print(stderr, "bench_read: error: {}\n", error.what());
    return 1;
  }
  return 0;
}
