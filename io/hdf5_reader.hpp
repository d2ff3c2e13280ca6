#pragma once
// Reads the small HDF5 result files the tool and its Python package write (bases, dynamics, gains)
// as values: numeric datasets as doubles with their shape, string attributes. Every failure is an
// InputError of one line naming the file and the HDF5 object. Datasets pass io's storage checks
// (no external or virtual storage, built-in filters only, declared size under the cap) first.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace wam::io {

struct NumericArray {
  std::vector<std::uint64_t> shape;  // {} for a scalar
  std::vector<double> values;        // row-major
};

class Hdf5Reader {
 public:
  // `expected` names what the file should be, for messages ("a basis file (wam-separability basis)").
  Hdf5Reader(const std::string& path, const std::string& expected);
  ~Hdf5Reader();
  Hdf5Reader(const Hdf5Reader&) = delete;
  Hdf5Reader& operator=(const Hdf5Reader&) = delete;

  const std::string& path() const { return path_; }
  bool exists(const std::string& object) const;  // a link at this absolute path ("/bases/0001/V")
  // Names in the group, in natural order; InputError if it is not a group.
  std::vector<std::string> children(const std::string& group) const;
  // An integer or float dataset, whole, converted to double.
  NumericArray numbers(const std::string& dataset) const;
  // A 1-D dataset of strings (fixed or variable length).
  std::vector<std::string> strings(const std::string& dataset) const;
  // A string attribute of a group or dataset ("/" for the root); nullopt when absent.
  std::optional<std::string> string_attribute(const std::string& object, const std::string& name) const;
  // A numeric scalar attribute; nullopt when absent.
  std::optional<double> number_attribute(const std::string& object, const std::string& name) const;
  // A boolean scalar attribute (the enum boolean FALSE / TRUE the tool and h5py write, or an
  // integer: nonzero is true); nullopt when absent, InputError when it is something else.
  std::optional<bool> boolean_attribute(const std::string& object, const std::string& name) const;

 private:
  std::string path_;
  std::uint64_t file_size_ = 0;
  struct File;
  std::unique_ptr<File> file_;
};

}  // namespace wam::io
