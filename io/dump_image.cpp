// DumpSet::open_image: a dump from a memory image, validated like a file on disk.
#include "wamsep/dump_reader.hpp"
#include "io/dump_state.hpp"
#include "io/printable_text.hpp"

namespace wam::io {

DumpSet DumpSet::open_image(const std::string& name, const void* data, std::size_t size,
                            std::vector<std::string>& problems) {
  silence_hdf5_errors();
  auto state = std::make_unique<State>();
  const std::size_t first = problems.size();
  load_dump_image(name, data, size, *state, problems);
  make_printable(problems, first);
  return DumpSet(std::move(state));
}

}  // namespace wam::io
