#pragma once
// An HDF5 result file described as values: groups, attributes and datasets, written in the order
// they were added by the one writer of every command's HDF5 output (tables, matrices, bases).
// Knows nothing of what the objects mean; upper layers describe their files with it and never
// see HDF5. Every dataset carries a one-line `description` attribute; strings are fixed-length
// UTF-8 (FORMAT.md advises against variable-length ones); booleans the enum FALSE = 0, TRUE = 1.
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "io/value.hpp"

namespace wam::io {

using AttributeValue = Value;
using DatasetValues = std::variant<std::vector<float>, std::vector<double>, std::vector<std::int64_t>,
                                   std::vector<std::string>, std::vector<bool>>;

class Hdf5Document {
 public:
  // An absolute path ("/bases/0001"); missing parents are made (without timestamps).
  void group(std::string path);
  // On the group at `object` ("/" for the root), which must exist by then.
  void attribute(std::string object, std::string name, AttributeValue value);
  // `name` inside the group at `group`; it may be a path ("camera/hinge": HDF5 makes the
  // intermediate groups). shape {}: a scalar, one value. Values are row-major, strings UTF-8.
  // `axes`: for each dimension, the name of the dataset beside it holding that axis' labels
  // (written as the attribute `axes`); empty: none.
  void dataset(std::string group, std::string name, std::vector<std::uint64_t> shape, DatasetValues values,
               std::string description, std::vector<std::string> axes = {});

  struct Group { std::string path; };
  struct Attribute { std::string object, name; AttributeValue value; };
  struct Dataset {
    std::string group, name;
    std::vector<std::uint64_t> shape;
    DatasetValues values;
    std::string description;
    std::vector<std::string> axes;
  };
  using Item = std::variant<Group, Attribute, Dataset>;
  const std::vector<Item>& items() const { return items_; }
  std::size_t data_bytes() const;  // about the values' size: a hint for the in-memory file

 private:
  std::vector<Item> items_;
};

// The file's bytes, built in memory (MemoryHdf5File) from the document and then `more` (if
// any); then the root attribute complete = TRUE (the enum boolean), written last, so that a
// reader that finds it knows every other object is complete. `name` is for messages. Throws
// InputError naming the file and the object on failure, std::logic_error for a dataset without
// a description.
std::vector<char> hdf5_image(const std::string& name, const Hdf5Document& document, const Hdf5Document* more = nullptr);

// hdf5_image written to `path` atomically (AtomicOutput: a temporary renamed into place), with
// the root attribute run_id (io::RunId of the document) before `complete`.
void write_hdf5_file(const std::string& path, const Hdf5Document& document);

}  // namespace wam::io
