#include "io/read_trace.hpp"

#include "io/printable_text.hpp"

namespace wam::io {
namespace {
ReadTracer current_tracer = nullptr;
void* current_context = nullptr;
}  // namespace

void set_read_tracer(ReadTracer tracer, void* context) {
  current_tracer = tracer;
  current_context = context;
}

void trace_read(const std::string& file, const std::string& object) {
  if (current_tracer) current_tracer(printable(file), printable(object), current_context);  // one line each
}

}  // namespace wam::io
