#pragma once
// Reads every object of a small HDF5 result file (basis, dynamics, gains: the files of
// io/hdf5_reader.hpp) once: each group's hard links, each object's header and attributes with
// their values (variable-length ones included, from the global heap), each dataset's values. For
// the validation in a child process (cli/contained_open.hpp): HDF5 1.10 can crash or loop on
// damaged metadata, and a file this reads to the end is one whose objects HDF5 has decoded once
// without either. Each object is traced (io/read_trace.hpp) before it is touched.
#include <string>

namespace wam::io {

// Throws InputError on the first object HDF5 cannot read (the in-process reader then meets the
// problem again and reports it in its own words).
void read_every_object(const std::string& path, const std::string& expected);

}  // namespace wam::io
