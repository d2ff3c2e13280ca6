// Names from a dump may hold any byte (issue 12 item 7): messages and tables show them through
// io::printable, one line each; CSV quotes them (RFC 4180) and reads them back; JSON escapes them.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "io/csv_reader.hpp"
#include "io/error.hpp"
#include "io/json_writer.hpp"
#include "io/printable_text.hpp"
#include "io/result_table.hpp"

using namespace wam;

TEST_CASE("printable escapes control bytes, C1 controls, line separators and bytes that are not UTF-8", "[text_escaping]") {
  using io::printable;
  CHECK(printable("task_0") == "task_0");
  CHECK(printable("bad\ntask") == "bad\\ntask");
  CHECK(printable("a\tb\rc") == "a\\tb\\rc");
  CHECK(printable(std::string("nul\0x", 5)) == "nul\\x00x");
  CHECK(printable("esc\x1b[31m del\x7f") == "esc\\x1b[31m del\\x7f");
  CHECK(printable("caf\xc3\xa9 \xe2\x9c\x93 \xf0\x9f\x99\x82") == "caf\xc3\xa9 \xe2\x9c\x93 \xf0\x9f\x99\x82");  // valid UTF-8 kept
  CHECK(printable("bad\xffutf8") == "bad\\xffutf8");
  CHECK(printable("cut\xe2\x9c") == "cut\\xe2\\x9c");       // a sequence cut short
  CHECK(printable("over\xc0\xaflong") == "over\\xc0\\xaflong");  // an overlong '/'
  CHECK(printable("sur\xed\xa0\x80") == "sur\\xed\\xa0\\x80");  // a UTF-16 surrogate
  CHECK(printable("c1\xc2\x85") == "c1\\u0085");
  CHECK(printable("ls\xe2\x80\xa8ps\xe2\x80\xa9") == "ls\\u2028ps\\u2029");
  // Idempotent, so a message may pass through it at every layer: a backslash stays one backslash.
  for (const std::string text : {"bad\ntask", "a\\nb", "bad\xff", "c1\xc2\x85"}) CHECK(printable(printable(text)) == printable(text));
}

TEST_CASE("an InputError is one line whatever its message holds", "[text_escaping]") {
  const InputError error(std::string("f.h5: /perturbations/camera/bad\ntask/neg: missing dataset"));
  CHECK(std::string(error.what()) == "f.h5: /perturbations/camera/bad\\ntask/neg: missing dataset");
}

TEST_CASE("CSV quotes fields with line breaks and reads them back, comments stay one line", "[text_escaping]") {
  io::ResultTable table;
  table.add("task", std::vector<std::string>{"plain", "new\nline", "cr\rhere", "com,ma", "quo\"te", "tab\there"});
  table.add("value", std::vector<double>{1, 2, 3, 4, 5, 6});
  const std::string csv = io::to_csv(table, {{"files", "a\nb.h5"}});
  CHECK(csv == "# files = a\\nb.h5\ntask,value\nplain,1\n\"new\nline\",2\n\"cr\rhere\",3\n\"com,ma\",4\n\"quo\"\"te\",5\ntab\there,6\n");
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "test_text_escaping";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "names.csv").string();
  std::ofstream(path) << csv;
  const auto back = io::CsvTable::read(path);
  REQUIRE(back.rows() == 6);
  CHECK(back.text(1, "task") == "new\nline");
  CHECK(back.text(2, "task") == "cr\rhere");
  CHECK(back.text(3, "task") == "com,ma");
  CHECK(back.text(4, "task") == "quo\"te");
  CHECK(back.number(5, "value") == 6);
  std::ofstream(path) << "task,value\n\"two\r\nlines\",1\nnext,2\n";  // CRLF inside a quoted field
  const auto crlf = io::CsvTable::read(path);
  REQUIRE(crlf.rows() == 2);
  CHECK(crlf.text(0, "task") == "two\nlines");
  try {
    std::ofstream(path) << "task,value\n\"a\nb\",1,9\n";
    io::CsvTable::read(path);
    FAIL("expected an InputError");
  } catch (const InputError& error) {
    CHECK(std::string(error.what()).find(": line 2: 3 fields, the header has 2") != std::string::npos);
  }
}

TEST_CASE("JSON escapes control bytes and keeps the text UTF-8", "[text_escaping]") {
  io::JsonWriter json;
  json.begin_array().value(std::string("new\nline\x01 tab\t q\" \xc3\xa9 bad\xff")).end_array();
  CHECK(json.str() == "[\n  \"new\\nline\\u0001 tab\\t q\\\" \xc3\xa9 bad\\ufffd\"\n]\n");
}
