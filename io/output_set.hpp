#pragma once
// The files of one run as one unit. Members are declared first (tables by reference: they must
// outlive write()); write() gives every table member the set's run id in its metadata, writes
// every temporary, and only when all are complete renames them all into place at once
// (commit_all: no catchable signal in between). An error or a signal before that leaves the
// earlier set as it was; after it the new set is whole. Only SIGKILL (or a crash) during the
// renames can leave some files new and others old: a reader detects that by their run ids.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "io/fnv1a.hpp"
#include "io/result_table.hpp"

namespace wam::io {

// A run id: 16 hex digits of a 64-bit FNV-1a digest of the options, tables and arrays of a set,
// so that the same results give the same id (and the same bytes), and different results, with
// overwhelming probability, different ones.
class RunId {
 public:
  RunId& add(std::string_view bytes);
  RunId& add(const Metadata& metadata);
  RunId& add(const ResultTable& table);
  RunId& add(const std::vector<Array>& arrays);
  std::string text() const;

 private:
  std::uint64_t state_ = kFnv1aOffset;
};

class OutputSet {
 public:
  void csv(std::string path, const ResultTable& table, Metadata metadata);
  void json(std::string path, const ResultTable& table, Metadata metadata);
  // A JSON document holding further tables after "rows" (io::to_json), e.g. predict's calibration.
  void json(std::string path, const ResultTable& table, Metadata metadata, NamedTables more);
  // PREFIX.csv and PREFIX.json of one table.
  void csv_and_json(const std::string& prefix, const ResultTable& table, const Metadata& metadata);
  // Arrays: extra datasets under / (the table's columns go under /rows).
  void hdf5(std::string path, const ResultTable& table, Metadata metadata);
  void hdf5(std::string path, const ResultTable& table, Metadata metadata, const std::vector<Array>& arrays);
  // Text derived from the tables (a report): written as given, not part of the run id.
  void text(std::string path, std::string text);

  // The digest of every table member's metadata, table and arrays.
  std::string run_id() const;
  // Writes the temporaries (the text formats on a thread of their own while HDF5 writes here),
  // then commits them all. Throws InputError naming the first file that failed; nothing renamed.
  // WAM_TEST_WRITE_DELAY_MS (tests only): a pause before each member, to widen the write phase.
  void write();

 private:
  enum class Format { csv, json, hdf5, text };
  struct Member {
    Format format;
    std::string path;
    const ResultTable* table = nullptr;
    Metadata metadata;
    const std::vector<Array>* arrays = nullptr;
    std::string text;
    NamedTables more;  // JSON only
  };
  std::vector<Member> members_;
};

}  // namespace wam::io
