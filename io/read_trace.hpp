#pragma once
// Where the reader is: the file and HDF5 object it is about to touch. A process that reads an
// untrusted dump in a child (inspect --deep) installs a tracer, so that when the HDF5 library
// crashes on damaged metadata the parent can still name the object. No tracer: no cost.
#include <string>

namespace wam::io {

using ReadTracer = void (*)(const std::string& file, const std::string& object, void* context);

// Installs `tracer` (nullptr removes it) for this process.
void set_read_tracer(ReadTracer tracer, void* context);
// Tells the tracer, if any, that `object` of `file` is about to be read.
void trace_read(const std::string& file, const std::string& object);

}  // namespace wam::io
