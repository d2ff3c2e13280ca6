#include "io/output_set.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <exception>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <thread>
#include <type_traits>
#include <variant>

#include "io/atomic_output.hpp"

namespace wam::io {

RunId& RunId::add(std::string_view bytes) {
  for (unsigned char c : bytes) fnv1a_mix(state_, c);
  return *this;
}

namespace {

void add_size(RunId& id, std::uint64_t size) { id.add(std::string_view(reinterpret_cast<const char*>(&size), sizeof size)); }

template <typename T>
void add_values(RunId& id, const std::vector<T>& values) {
  add_size(id, values.size());
  if constexpr (std::is_same_v<T, bool>) {
    for (bool value : values) id.add(value ? std::string_view("1") : std::string_view("0"));
  } else if constexpr (std::is_same_v<T, std::string>) {
    for (const auto& value : values) add_size(id, value.size()), id.add(value);
  } else {
    id.add(std::string_view(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T)));
  }
}

}  // namespace

RunId& RunId::add(const Metadata& metadata) {
  for (const auto& [key, value] : metadata) {
    add_size(*this, key.size()), add(key), add_size(*this, value.index());
    std::visit(
        [&](const auto& v) {
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, std::string>) add_size(*this, v.size()), add(v);
          else if constexpr (std::is_arithmetic_v<T>) add(std::string_view(reinterpret_cast<const char*>(&v), sizeof v));
          else add_values(*this, v);
        },
        value);
  }
  return *this;
}

RunId& RunId::add(const ResultTable& table) {
  add_size(*this, table.rows());
  for (const auto& column : table.columns()) {
    add_size(*this, column.name.size()), add(column.name), add_size(*this, column.width);
    std::visit([&](const auto& values) { add_values(*this, values); }, column.values);
  }
  return *this;
}

RunId& RunId::add(const Hdf5Document& document) {
  for (const auto& item : document.items()) {
    add_size(*this, item.index());
    if (const auto* group = std::get_if<Hdf5Document::Group>(&item)) {
      add_size(*this, group->path.size()), add(group->path);
    } else if (const auto* attribute = std::get_if<Hdf5Document::Attribute>(&item)) {
      add_size(*this, attribute->object.size()), add(attribute->object);
      add(Metadata{{attribute->name, attribute->value}});
    } else {
      const auto& dataset = std::get<Hdf5Document::Dataset>(item);
      add_size(*this, dataset.group.size()), add(dataset.group), add_size(*this, dataset.name.size()), add(dataset.name);
      for (auto extent : dataset.shape) add_size(*this, extent);
      std::visit([&](const auto& values) { add_values(*this, values); }, dataset.values);
    }
  }
  return *this;
}

std::string RunId::text() const { return digest_text(state_); }

void OutputSet::csv(std::string path, const ResultTable& table) {
  members_.push_back({Format::csv, std::move(path), &table, {}, nullptr, {}, {}, {}});
}
void OutputSet::json(std::string path, const ResultTable* table, Metadata metadata, std::vector<std::string> describes,
                     NamedTables more) {
  members_.push_back({Format::json, std::move(path), table, std::move(metadata), nullptr, {}, std::move(describes), std::move(more)});
}
void OutputSet::csv_and_json(const std::string& prefix, const ResultTable& table, const Metadata& metadata) {
  csv(prefix + ".csv", table);
  json(prefix + ".json", &table, metadata, {prefix + ".csv"});
}
void OutputSet::hdf5(std::string path, const ResultTable& table, Metadata metadata, const Hdf5Document* extras) {
  members_.push_back({Format::hdf5, std::move(path), &table, std::move(metadata), extras, {}, {}, {}});
}
void OutputSet::text(std::string path, std::string text) {
  members_.push_back({Format::text, std::move(path), nullptr, {}, nullptr, std::move(text), {}, {}});
}

std::string OutputSet::run_id() const {
  RunId id;
  for (const auto& member : members_) {
    if (member.format == Format::text) continue;
    id.add(std::string_view(member.format == Format::csv ? "csv" : member.format == Format::json ? "json" : "hdf5"));
    id.add(member.metadata);
    if (member.table) id.add(*member.table);
    for (const auto& [name, table] : member.more) id.add(name).add(*table);
    if (member.extras) id.add(*member.extras);
  }
  return id.text();
}

std::vector<DescribedFile> OutputSet::described_files(const Member& json) const {
  std::vector<DescribedFile> files;
  for (const auto& path : json.describes) {
    const auto member = std::find_if(members_.begin(), members_.end(), [&](const Member& m) { return m.path == path; });
    if (member == members_.end() || (member->format != Format::csv && member->format != Format::hdf5))
      throw std::logic_error(json.path + " describes " + path + ", which is no CSV or HDF5 member of its set");
    files.push_back({std::filesystem::path(path).filename().string(),
                     member->format == Format::csv ? DescribedFile::Format::csv : DescribedFile::Format::hdf5, member->table});
  }
  return files;
}

namespace {

void test_write_delay() {
  static const long delay_ms = [] {
    const char* text = std::getenv("WAM_TEST_WRITE_DELAY_MS");
    return text ? std::strtol(text, nullptr, 10) : 0L;
  }();
  if (delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
}

}  // namespace

void OutputSet::write() {
  const std::string id = run_id();
  for (const auto& member : members_)
    if (member.format == Format::json) described_files(member);  // a bug in the set's declaration stops it here
  // Runs writing to one folder take turns from the first temporary to the last rename (README, "Outputs").
  std::optional<OutputLock> lock;
  if (!members_.empty()) lock.emplace(std::filesystem::path(members_.front().path).parent_path().string());
  std::deque<AtomicOutput> outputs;  // in member order
  for (auto& member : members_) {
    outputs.emplace_back(member.path);
    if (member.format == Format::json || member.format == Format::hdf5) member.metadata.emplace_back("run_id", id);
  }
  // The text formats are formatted and written on their own thread while HDF5 (not thread-safe)
  // writes here; the first error stops the set before anything is renamed.
  std::exception_ptr text_error, hdf5_error;
  auto capture = [](std::exception_ptr& error, auto&& write) {
    try {
      write();
    } catch (...) {
      error = std::current_exception();
    }
  };
  std::thread texts([&] {
    capture(text_error, [&] {
      for (std::size_t i = 0; i < members_.size(); ++i) {
        const Member& m = members_[i];
        if (m.format == Format::hdf5) continue;
        test_write_delay();
        if (m.format == Format::csv) write_temporary(outputs[i], to_csv(*m.table, id));
        else if (m.format == Format::json) write_temporary(outputs[i], to_json(m.table, m.metadata, described_files(m), "rows", m.more));
        else write_temporary(outputs[i], m.text);
      }
    });
  });
  capture(hdf5_error, [&] {
    for (std::size_t i = 0; i < members_.size(); ++i) {
      const Member& m = members_[i];
      if (m.format != Format::hdf5) continue;
      test_write_delay();
      const auto image = to_hdf5_image(outputs[i].temporary_path(), *m.table, m.metadata, m.extras);
      write_temporary(outputs[i], std::string_view(image.data(), image.size()));
    }
  });
  texts.join();
  for (const auto& error : {text_error, hdf5_error})
    if (error) std::rethrow_exception(error);
  std::vector<AtomicOutput*> all;
  for (auto& output : outputs) all.push_back(&output);
  commit_all(all);
}

}  // namespace wam::io
