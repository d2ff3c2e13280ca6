#pragma once
// What the readers of the tool's result files (analysis/basis_file.cpp, analysis/dynamics_file.cpp)
// and their users check the same way: the one-line InputError naming the file and the object, a
// shape in words, the timesteps' matching, a complete file, finite values, layer indices.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "io/hdf5_reader.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {

// "<path>: <object>: <what>", escaped (io::printable).
InputError file_error(const std::string& path, const std::string& object, const std::string& what);

// "3 x 4", or "a scalar".
std::string shape_text(const std::vector<std::uint64_t>& shape);

// Within a relative 1e-6 (the timesteps' matching everywhere).
bool same_timestep(double a, double b);

// "/" + name: a root object's path.
std::string root_object(const char* name);

// values[offset ...] as a rows x cols row-major matrix.
Eigen::MatrixXd matrix_at(const std::vector<double>& values, std::size_t offset, Eigen::Index rows, Eigen::Index cols);

// InputError naming `object` when a value is not finite.
void check_finite(const io::NumericArray& array, const std::string& path, const std::string& object);

// The root attribute complete: must be TRUE where present (`required`: and present); `what` names
// the file kind for messages ("basis output").
void check_complete(const io::Hdf5Reader& file, bool required, const char* what);

// The values of a 1-D dataset as layer indices (integers 0 to 1e6); InputError naming `object`
// otherwise, `expected` saying how many ("L + 1 >= 2 layer indices").
std::vector<int> layer_indices(const io::NumericArray& array, const std::string& path, const std::string& object, std::uint64_t at_least,
                               const char* expected);

}  // namespace wam::analysis
