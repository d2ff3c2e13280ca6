#pragma once
// Checks an input path before anything opens it: opening a FIFO blocks until a writer comes,
// and a directory or a device is no dump or CSV either. Only a regular file (or a link to one)
// is accepted; the check itself never blocks (stat, then an open with O_NONBLOCK).
#include <optional>
#include <string>

namespace wam::io {

// Why `path` cannot be read as an input file: one line naming it ("PATH: cannot open: is a FIFO
// (named pipe), not a regular file; expected FORMAT"), or nullopt when it is a readable regular
// file. `expected` names what the file should be ("an HDF5 activation dump", "a CSV file").
std::optional<std::string> refuse_input_file(const std::string& path, const std::string& expected);

}  // namespace wam::io
