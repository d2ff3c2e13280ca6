#pragma once
// A typed value of an output's options and attributes: JSON writes it as a string, boolean,
// number or list, HDF5 as a fixed-length UTF-8 string, an enum boolean (FALSE = 0, TRUE = 1, as
// h5py reads numpy's bool), an integer or a double attribute (a list: a 1-D array). A call site
// states the type by the value it passes: "rms", true, std::int64_t{3}, 10.0, a vector.
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace wam::io {

using Value = std::variant<std::string, bool, std::int64_t, std::uint64_t, double, std::vector<std::string>,
                           std::vector<std::int64_t>, std::vector<double>>;

// Option name -> value, in the order written.
using Metadata = std::vector<std::pair<std::string, Value>>;

// The value for people (report.md): text as it is, true / false, numbers in shortest round-trip
// form, lists joined by ", " (an empty one: "none").
std::string value_text(const Value& value);

}  // namespace wam::io
