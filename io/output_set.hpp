#pragma once
// The files of one run as one unit. Members are declared first (tables and documents by
// reference: they must outlive write()); write() gives every member the set's run id (HDF5 and
// JSON: the option run_id; CSV: a last column run_id), writes every temporary, and only when all
// are complete renames them all into place at once (commit_all: no catchable signal in between).
// An error or a signal before that leaves the earlier set as it was; after it the new set is
// whole. Only SIGKILL (or a crash) during the renames can leave some files new and others old: a
// reader detects that by their run ids.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "io/fnv1a.hpp"
#include "io/hdf5_document.hpp"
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
  RunId& add(const Hdf5Document& document);
  std::string text() const;

 private:
  std::uint64_t state_ = kFnv1aOffset;
};

class OutputSet {
 public:
  // A plain table (no options in it: they are in the JSON that describes it).
  void csv(std::string path, const ResultTable& table);
  // The options, the rows of `table` (if any) and, under "files", the other members named in
  // `describes` (paths given to csv() / hdf5(), before or after): their format and columns.
  void json(std::string path, const ResultTable* table, Metadata metadata, std::vector<std::string> describes = {},
            NamedTables more = {});  // `more`: further tables after the rows (io::to_json), e.g. predict's calibration
  // PREFIX.csv and PREFIX.json (the options, describing PREFIX.csv) of one table.
  void csv_and_json(const std::string& prefix, const ResultTable& table, const Metadata& metadata);
  // The table's columns go under /rows, the options are root attributes; `extras` (arrays,
  // matrices) follow.
  void hdf5(std::string path, const ResultTable& table, Metadata metadata, const Hdf5Document* extras = nullptr);
  // Text derived from the tables (a report): written as given, not part of the run id.
  void text(std::string path, std::string text);

  // The digest of every table member's metadata, table and extras.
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
    const Hdf5Document* extras = nullptr;
    std::string text;
    std::vector<std::string> describes;
    NamedTables more;  // JSON only
  };
  std::vector<DescribedFile> described_files(const Member& json) const;
  std::vector<Member> members_;
};

}  // namespace wam::io
