#include "io/hdf5_document.hpp"

#include <fmt/format.h>

#include "io/atomic_output.hpp"
#include "io/hdf5_write.hpp"
#include "io/output_set.hpp"

namespace wam::io {

void Hdf5Document::group(std::string path) { items_.push_back(Group{std::move(path)}); }

void Hdf5Document::attribute(std::string object, std::string name, AttributeValue value) {
  items_.push_back(Attribute{std::move(object), std::move(name), std::move(value)});
}

void Hdf5Document::dataset(std::string group, std::string name, std::vector<std::uint64_t> shape, DatasetValues values,
                           std::string description, std::vector<std::string> axes) {
  if (description.empty()) throw std::logic_error("dataset " + name + " has no description");
  if (!axes.empty() && axes.size() != shape.size())
    throw std::logic_error(fmt::format("dataset {}: {} axes for {} dimensions", name, axes.size(), shape.size()));
  items_.push_back(Dataset{std::move(group), std::move(name), std::move(shape), std::move(values), std::move(description),
                           std::move(axes)});
}

std::size_t Hdf5Document::data_bytes() const {
  std::size_t bytes = 0;
  for (const auto& item : items_) {
    if (const auto* dataset = std::get_if<Dataset>(&item))
      std::visit(
          [&](const auto& values) {
            using T = typename std::decay_t<decltype(values)>::value_type;
            if constexpr (std::is_same_v<T, std::string>) {
              for (const auto& value : values) bytes += value.size();
            } else {
              bytes += values.size() * sizeof(T);
            }
          },
          dataset->values);
  }
  return bytes;
}

namespace {

// Keeps the group last written to open, so that a run of items on one group opens it once.
class GroupCursor {
 public:
  GroupCursor(hid_t file, const std::string& name) : file_(file), name_(name) {}
  Hdf5Target at(const std::string& path) {
    if (path.empty() || path == "/") return {file_, name_};
    if (path != path_) {
      handle_ = Hdf5Handle();
      handle_ = Hdf5Handle(H5Gopen2(file_, path.c_str(), H5P_DEFAULT));
      check_hdf5(handle_.get(), name_, path, "opening group");
      path_ = path;
    }
    return {handle_.get(), name_};
  }
  void created(const std::string& path, Hdf5Handle group) {
    handle_ = std::move(group);
    path_ = path;
  }

 private:
  hid_t file_;
  const std::string& name_;
  std::string path_;
  Hdf5Handle handle_;
};

void write_value_attribute(Hdf5Target target, const std::string& name, const Value& value) {
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::string>) write_fixed_string_attribute(target, name, v);
        else if constexpr (std::is_same_v<T, bool>) write_boolean_attribute(target, name, v);
        else if constexpr (std::is_same_v<T, std::int64_t>) write_integer_attribute(target, name, v);
        else if constexpr (std::is_same_v<T, std::uint64_t>) write_unsigned_attribute(target, name, v);
        else if constexpr (std::is_same_v<T, double>) write_double_attribute(target, name, v);
        else if constexpr (std::is_same_v<T, std::vector<std::string>>) write_fixed_strings_attribute(target, name, v);
        else if constexpr (std::is_same_v<T, std::vector<std::int64_t>>) write_integers_attribute(target, name, v);
        else write_doubles_attribute(target, name, v, {v.size()});
      },
      value);
}

void write_dataset_item(Hdf5Target target, const Hdf5Document::Dataset& dataset) {
  std::visit(
      [&](const auto& values) {
        using T = typename std::decay_t<decltype(values)>::value_type;
        std::uint64_t count = 1;
        for (auto d : dataset.shape) count *= d;
        if (count != values.size())
          throw std::logic_error(fmt::format("{}: {} values for shape of {}", dataset.name, values.size(), count));
        if constexpr (std::is_same_v<T, std::string>) {
          if (dataset.shape.size() != 1) throw std::logic_error(dataset.name + ": strings are written as 1-D datasets");
          write_strings_dataset(target, dataset.name, values);
        } else if constexpr (std::is_same_v<T, bool>) {
          if (dataset.shape.empty()) throw std::logic_error(dataset.name + ": booleans are written as arrays");
          write_booleans_dataset(target, dataset.name, dataset.shape, values);
        } else if (dataset.shape.empty()) {
          write_scalar_dataset(target, dataset.name, values.front());
        } else {
          write_dataset(target, dataset.name, dataset.shape, values.data());
        }
      },
      dataset.values);
  Hdf5Handle written(H5Dopen2(target.location, dataset.name.c_str(), H5P_DEFAULT));
  check_hdf5(written.get(), target.file, dataset.name, "opening dataset");
  const Hdf5Target on{written.get(), target.file};
  write_fixed_string_attribute(on, "description", dataset.description);
  if (!dataset.axes.empty()) write_fixed_strings_attribute(on, "axes", dataset.axes);
}

void write_items(GroupCursor& cursor, const std::string& name, hid_t file, const Hdf5Document& document) {
  for (const auto& item : document.items()) {
    if (const auto* group = std::get_if<Hdf5Document::Group>(&item)) {
      cursor.created(group->path, create_group({file, name}, group->path));
    } else if (const auto* attribute = std::get_if<Hdf5Document::Attribute>(&item)) {
      write_value_attribute(cursor.at(attribute->object), attribute->name, attribute->value);
    } else {
      const auto& dataset = std::get<Hdf5Document::Dataset>(item);
      write_dataset_item(cursor.at(dataset.group), dataset);
    }
  }
}

}  // namespace

std::vector<char> hdf5_image(const std::string& name, const Hdf5Document& document, const Hdf5Document* more) {
  MemoryHdf5File file(name, document.data_bytes() + (more ? more->data_bytes() : 0));
  {
    GroupCursor cursor(file.get(), name);
    write_items(cursor, name, file.get(), document);
    if (more) write_items(cursor, name, file.get(), *more);
  }
  write_boolean_attribute({file.get(), name}, "complete", true);
  return file.image();
}

void write_hdf5_file(const std::string& path, const Hdf5Document& document) {
  AtomicOutput output(path);
  Hdf5Document id;  // the file is a set of one (README, "Outputs"): the same contents give the same id
  id.attribute("/", "run_id", RunId().add(document).text());
  const auto image = hdf5_image(path, document, &id);
  write_temporary(output, std::string_view(image.data(), image.size()));
  output.commit();
}

}  // namespace wam::io
