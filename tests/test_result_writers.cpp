// The result writers (io/result_table, io/hdf5_document, io/output_set): a CSV is a plain RFC 4180
// table, the options are typed in JSON and HDF5, every dataset is described, strings are
// fixed-length and booleans the FALSE / TRUE enum.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <limits>

#include "io/hdf5_document.hpp"
#include "io/hdf5_handle.hpp"
#include "io/output_set.hpp"
#include "io/result_table.hpp"
#include "cli_runner.hpp"

using namespace wam;

namespace {

io::ResultTable small_table() {
  io::ResultTable table;
  table.add("task", "a task name", std::vector<std::string>{"plain", "com,ma", "quo\"te", "line\nbreak", ""});
  table.add("layer", "a layer", std::vector<std::int64_t>{0, 5, -1, 12, 3});
  table.add("loss", "a loss", std::vector<double>{0.1, 1e-07, 10, 1.0 / 3, 2.5});
  table.add("w", "a vector", std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, 2);
  table.add("converged", "a flag", std::vector<bool>{true, false, true, true, false});
  return table;
}

std::string scratch(const std::string& name) {
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "test_result_writers";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// An attribute of `object` in the file at `path`, opened for a look at its type and dataspace.
struct OpenAttribute {
  io::Hdf5Handle file, object, attribute, type, space;
  OpenAttribute(const std::string& path, const std::string& object_path, const std::string& name)
      : file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)),
        object(H5Oopen(file.get(), object_path.c_str(), H5P_DEFAULT)),
        attribute(H5Aopen(object.get(), name.c_str(), H5P_DEFAULT)),
        type(H5Aget_type(attribute.get())),
        space(H5Aget_space(attribute.get())) {}
  H5T_class_t type_class() const { return H5Tget_class(type.get()); }
  hssize_t points() const { return H5Sget_simple_extent_npoints(space.get()); }
  bool scalar() const { return H5Sget_simple_extent_type(space.get()) == H5S_SCALAR; }
  std::string text() const {  // a fixed-length string attribute
    std::string value(H5Tget_size(type.get()), '\0');
    H5Aread(attribute.get(), type.get(), value.data());
    return value.substr(0, value.find('\0'));
  }
};

bool is_boolean_enum(hid_t type) {
  if (H5Tget_class(type) != H5T_ENUM || H5Tget_nmembers(type) != 2 || H5Tget_size(type) != 1) return false;
  char name[8] = {};
  std::int8_t value = 1;
  H5Tenum_nameof(type, &value, name, sizeof name);
  return std::string(name) == "TRUE";
}

}  // namespace

TEST_CASE("CSV: the header row first, no comment lines, RFC 4180 quoting, true / false, vectors as name_k", "[result_writers]") {
  const std::string csv = io::to_csv(small_table());
  CHECK(csv ==
        "task,layer,loss,w_0,w_1,converged\n"
        "plain,0,0.1,1,2,true\n"
        "\"com,ma\",5,1e-07,3,4,false\n"
        "\"quo\"\"te\",-1,10,5,6,true\n"
        "\"line\nbreak\",12,0.3333333333333333,7,8,true\n"
        ",3,2.5,9,10,false\n");
  // With a run id: one more column, the same in every row.
  const std::string with_id = io::to_csv(small_table(), "0123456789abcdef");
  CHECK(with_id.rfind("task,layer,loss,w_0,w_1,converged,run_id\nplain,0,0.1,1,2,true,0123456789abcdef\n", 0) == 0);
  CHECK(count_lines(with_id) == 7);  // a header and five rows, one of them over two lines
  // A header name that needs quoting is quoted too.
  io::ResultTable odd;
  odd.add("a,b", "an odd name", std::vector<std::int64_t>{1});
  CHECK(io::to_csv(odd) == "\"a,b\"\n1\n");
}

TEST_CASE("JSON: options typed (strings, booleans, integers, doubles, lists), files described, rows typed", "[result_writers]") {
  const io::Metadata metadata{{"command", "test"},
                              {"center", false},
                              {"permutations", std::int64_t{100}},
                              {"seed", std::numeric_limits<std::uint64_t>::max()},
                              {"C", 10.0},
                              {"alpha", 0.05},
                              {"files", std::vector<std::string>{"a.h5", "b,c.h5"}},
                              {"layers", std::vector<std::int64_t>{0, 5}},
                              {"timesteps", std::vector<double>{0.0, 0.029200000688433647}},
                              {"warnings", std::vector<std::string>{}}};
  const auto table = small_table();
  const std::string json = io::to_json(&table, metadata, {{"out.csv", io::DescribedFile::Format::csv, &table}});
  for (const std::string expected :
       {"\"command\": \"test\",", "\"center\": false,", "\"permutations\": 100,", "\"seed\": 18446744073709551615,", "\"C\": 10,",
        "\"alpha\": 0.05,", "\"files\": [\n      \"a.h5\",\n      \"b,c.h5\"\n    ],", "\"layers\": [\n      0,\n      5\n    ],",
        "\"timesteps\": [\n      0,\n      0.029200000688433647\n    ],", "\"warnings\": []"}) {
    INFO(expected);
    CHECK(json.find(expected) != std::string::npos);
  }
  // The CSV's columns, each with its type and description, as the CSV's header names them.
  CHECK(json.find("\"out.csv\": {\n      \"format\": \"csv\",") != std::string::npos);
  CHECK(json.find("\"rows\": 5,") != std::string::npos);
  CHECK(json.find("\"name\": \"w_1\",\n          \"type\": \"number\",\n          \"description\": \"a vector (entry 1 of 2)\"") !=
        std::string::npos);
  CHECK(json.find("\"name\": \"converged\",\n          \"type\": \"boolean\",") != std::string::npos);
  CHECK(json.find("\"name\": \"layer\",\n          \"type\": \"integer\",") != std::string::npos);
  CHECK(json.find("\"name\": \"task\",\n          \"type\": \"string\",") != std::string::npos);
  // Rows: booleans as booleans, vectors as arrays.
  CHECK(json.find("\"converged\": true") != std::string::npos);
  CHECK(json.find("\"w\": [\n        1,\n        2\n      ],") != std::string::npos);
  // Without a table: the options and the files only.
  const std::string lean = io::to_json(nullptr, metadata, {{"out.csv", io::DescribedFile::Format::csv, &table}});
  CHECK(lean.find("\"rows\": [") == std::string::npos);
  CHECK(lean.find("\"files\": {") != std::string::npos);
  CHECK(io::value_text(metadata[6].second) == "a.h5, b,c.h5");
  CHECK(io::value_text(metadata[4].second) == "10");
  CHECK(io::value_text(metadata[1].second) == "false");
  CHECK(io::value_text(metadata[9].second) == "none");  // an empty list
}

TEST_CASE("HDF5: typed root attributes, described datasets, fixed-length strings, enum booleans, complete = TRUE", "[result_writers]") {
  const io::Metadata metadata{{"scale", "rms"},
                              {"center", true},
                              {"components", std::int64_t{3}},
                              {"seed", std::uint64_t{20260101}},
                              {"C", 10.0},
                              {"files", std::vector<std::string>{"a.h5", "longer name.h5"}},
                              {"layers", std::vector<std::int64_t>{0, 5, 11}},
                              {"timesteps", std::vector<double>{0.5}},
                              {"warnings", std::vector<std::string>{}}};
  io::Hdf5Document extras;
  extras.group("/pairwise/m/p");
  extras.attribute("/pairwise/m/p", "model", "m");
  extras.dataset("/pairwise/m/p", "tasks", {2}, std::vector<std::string>{"a", "b, c"}, "the tasks");
  extras.dataset("/pairwise/m/p", "hinge", {2, 2}, std::vector<double>{0, 1, 1, 0}, "a matrix", {"tasks", "tasks"});
  const auto table = small_table();
  const std::string path = scratch("typed.h5");
  const auto image = io::to_hdf5_image(path, table, metadata, &extras);
  std::ofstream(path, std::ios::binary).write(image.data(), static_cast<std::streamsize>(image.size()));

  const OpenAttribute scale(path, "/", "scale");
  CHECK(scale.type_class() == H5T_STRING);
  CHECK(H5Tis_variable_str(scale.type.get()) == 0);
  CHECK(H5Tget_cset(scale.type.get()) == H5T_CSET_UTF8);
  CHECK(scale.text() == "rms");
  CHECK(is_boolean_enum(OpenAttribute(path, "/", "center").type.get()));
  CHECK(is_boolean_enum(OpenAttribute(path, "/", "complete").type.get()));
  const OpenAttribute components(path, "/", "components");
  CHECK(components.type_class() == H5T_INTEGER);
  CHECK(H5Tget_sign(components.type.get()) == H5T_SGN_2);
  CHECK(components.scalar());
  CHECK(H5Tget_sign(OpenAttribute(path, "/", "seed").type.get()) == H5T_SGN_NONE);
  CHECK(OpenAttribute(path, "/", "C").type_class() == H5T_FLOAT);
  const OpenAttribute files(path, "/", "files");
  CHECK(files.type_class() == H5T_STRING);
  CHECK(H5Tis_variable_str(files.type.get()) == 0);
  CHECK(H5Tget_size(files.type.get()) == 14);  // the longest name
  CHECK(files.points() == 2);
  const OpenAttribute layers(path, "/", "layers");
  CHECK(layers.type_class() == H5T_INTEGER);
  CHECK(layers.points() == 3);
  CHECK(OpenAttribute(path, "/", "timesteps").type_class() == H5T_FLOAT);
  const OpenAttribute warnings(path, "/", "warnings");
  CHECK(!warnings.scalar());
  CHECK(warnings.points() == 0);  // an empty list

  // Every dataset carries a description; strings are fixed-length; the flag column is the enum.
  for (const std::string dataset : {"/rows/task", "/rows/layer", "/rows/loss", "/rows/w", "/rows/converged", "/pairwise/m/p/tasks",
                                    "/pairwise/m/p/hinge"}) {
    INFO(dataset);
    const OpenAttribute description(path, dataset, "description");
    CHECK(description.type_class() == H5T_STRING);
    CHECK(H5Tis_variable_str(description.type.get()) == 0);
    CHECK(!description.text().empty());
  }
  CHECK(OpenAttribute(path, "/rows/loss", "description").text() == "a loss");
  io::Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  io::Hdf5Handle task(H5Dopen2(file.get(), "/rows/task", H5P_DEFAULT));
  io::Hdf5Handle task_type(H5Dget_type(task.get()));
  CHECK(H5Tget_class(task_type.get()) == H5T_STRING);
  CHECK(H5Tis_variable_str(task_type.get()) == 0);
  CHECK(H5Tget_size(task_type.get()) == 10);  // "line\nbreak"
  io::Hdf5Handle converged(H5Dopen2(file.get(), "/rows/converged", H5P_DEFAULT));
  io::Hdf5Handle converged_type(H5Dget_type(converged.get()));
  CHECK(is_boolean_enum(converged_type.get()));
  std::int8_t flags[5] = {};
  H5Dread(converged.get(), converged_type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, flags);
  CHECK((flags[0] == 1 && flags[1] == 0 && flags[3] == 1 && flags[4] == 0));
  const OpenAttribute axes(path, "/pairwise/m/p/hinge", "axes");
  CHECK(axes.points() == 2);
  CHECK(OpenAttribute(path, "/pairwise/m/p", "model").text() == "m");
}

TEST_CASE("a dataset without a description, or with axes that do not match its shape, is a bug", "[result_writers]") {
  io::Hdf5Document document;
  CHECK_THROWS_AS(document.dataset("/", "x", {2}, std::vector<double>{1, 2}, ""), std::logic_error);
  CHECK_THROWS_AS(document.dataset("/", "x", {2, 2}, std::vector<double>{1, 2, 3, 4}, "a matrix", {"rows"}), std::logic_error);
  CHECK_NOTHROW(document.dataset("/", "x", {2}, std::vector<double>{1, 2}, "a vector"));
}

TEST_CASE("output set: the JSON describes its set's CSVs; the CSVs carry the set's run id; a JSON naming no member is a bug",
          "[result_writers]") {
  const auto table = small_table();
  const std::string prefix = scratch("set");
  io::OutputSet set;
  set.csv_and_json(prefix, table, {{"command", "test"}});
  set.write();
  const std::string csv = read_whole_file(prefix + ".csv"), json = read_whole_file(prefix + ".json");
  CHECK(csv.rfind("task,layer,loss,w_0,w_1,converged,run_id\n", 0) == 0);
  const auto at = json.find("\"run_id\": \"");
  REQUIRE(at != std::string::npos);
  const std::string id = json.substr(at + 11, 16);
  CHECK(csv.find(",true," + id + "\n") != std::string::npos);
  CHECK(json.find("\"set.csv\": {") != std::string::npos);
  CHECK(json.find("\"name\": \"run_id\",\n          \"type\": \"string\",") != std::string::npos);

  io::OutputSet broken;
  broken.json(prefix + "_broken.json", &table, {}, {prefix + "_missing.csv"});
  CHECK_THROWS_AS(broken.write(), std::logic_error);
  CHECK(!std::filesystem::exists(prefix + "_broken.json"));
}
