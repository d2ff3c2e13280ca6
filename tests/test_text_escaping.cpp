// Names from a dump may hold any byte (issue 12 item 7): messages and tables show them through
// io::printable, one line each; CSV quotes them (RFC 4180) and reads them back; JSON escapes them.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "io/csv_reader.hpp"
#include "wamsep/error.hpp"
#include "io/json_writer.hpp"
#include "io/printable_text.hpp"
#include "io/result_table.hpp"
#include "cli_runner.hpp"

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

TEST_CASE("CSV quotes fields with line breaks and reads them back", "[text_escaping]") {
  io::ResultTable table;
  table.add("task", "a name", std::vector<std::string>{"plain", "new\nline", "cr\rhere", "com,ma", "quo\"te", "tab\there"});
  table.add("value", "a number", std::vector<double>{1, 2, 3, 4, 5, 6});
  const std::string csv = io::to_csv(table);
  CHECK(csv == "task,value\nplain,1\n\"new\nline\",2\n\"cr\rhere\",3\n\"com,ma\",4\n\"quo\"\"te\",5\ntab\there,6\n");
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
  std::ofstream(path) << "task,value\n#hash,1\n";  // a plain table: a name starting with '#' is a name, not a comment
  const auto hash = io::CsvTable::read(path);
  REQUIRE(hash.rows() == 1);
  CHECK(hash.text(0, "task") == "#hash");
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

namespace {

const std::string faults = std::string(WAM_SOURCE_DIR) + "/tests/faults/";
const std::string corpus = std::string(WAM_BINARY_DIR) + "/bad_dumps/";

// Every line of `text` printable: no control byte but the line ends, no byte that is not UTF-8.
bool printable_lines(const std::string& text) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if ((c < 0x20 && c != '\n') || c == 0x7F || c == 0xFF) return false;
  }
  return true;
}

int lines_containing(const std::string& text, const std::string& part) {
  int count = 0;
  for (std::size_t start = 0, end; (end = text.find('\n', start)) != std::string::npos; start = end + 1)
    count += text.substr(start, end - start).find(part) != std::string::npos;
  return count;
}

}  // namespace

// Issue 12 item 7: names come from the file and may hold any byte; messages stay one line.
TEST_CASE("text escaping: a newline in a task name is escaped: the error is one line", "[text_escaping]") {
  const std::string path = faults + "bad_task_with_newline_name.h5";
  const std::string line = "wam-separability: error: " + path + ": /perturbations/camera/bad\\ntask/neg: missing dataset\n";
  const CliResult separability = run_cli("separability " + path);
  CHECK(separability.exit_code == 1);
  CHECK(separability.err == line);
  const CliResult inspect = run_cli("inspect " + path);
  CHECK(inspect.exit_code == 1);
  CHECK(inspect.err == line);
  const CliResult deep = run_cli("inspect --deep " + path);
  CHECK(deep.exit_code == 1);
  CHECK(deep.err == line);
}

TEST_CASE("text escaping: names with control bytes, pipes and bytes that are not UTF-8 give one line per table row", "[text_escaping]") {
  const std::string path = corpus + "control_char_names.h5", out = corpus + "control_out";
  const std::vector<std::string> shown = {"bad\\xffutf8", "new\\nline", "pipe|bar", "tab\\there"};
  const CliResult inspect = run_cli("inspect " + path);
  INFO(inspect.out << inspect.err);
  REQUIRE(inspect.exit_code == 0);
  CHECK(printable_lines(inspect.out));
  CHECK(inspect.out.find("model          m\\x1b[31m\n") != std::string::npos);
  for (const auto& name : shown) CHECK(lines_containing(inspect.out, "camera         " + name) == 1);
  for (const std::string command : {"separability", "pairwise", "groups", "predict"})
    for (const std::string markdown : {"", " --markdown"}) {
      const CliResult result = run_cli(command + " " + path + markdown);
      INFO(command << markdown << "\n" << result.out << result.err);
      REQUIRE(result.exit_code == 0);
      CHECK(printable_lines(result.out));
      CHECK(result.out.find("new\\nline") != std::string::npos);
      if (markdown.empty()) CHECK(result.out.find("pipe|bar") != std::string::npos);
      else CHECK(result.out.find("pipe\\|bar") != std::string::npos);
    }
  const CliResult separability = run_cli("separability " + path);
  CHECK(lines_containing(separability.out, "m\\x1b[31m  camera") == 4);  // a row per task, each one line
  const CliResult analyze = run_cli("analyze " + path + " -o " + out + "_report");
  INFO(analyze.err);
  REQUIRE(analyze.exit_code == 0);
  CHECK(printable_lines(analyze.out));
  CHECK(printable_lines(read_whole_file(out + "_report/report.md")));
  CHECK(analyze.out.find("| pipe\\|bar |") != std::string::npos);
  // The outputs keep the exact names: CSV quoted by RFC 4180, JSON escaped by its rules (and
  // UTF-8: a byte that is not becomes U+FFFD there).
  REQUIRE(run_cli("pairwise " + path + " -o " + out).exit_code == 0);
  REQUIRE(run_cli("separability " + path + " -o " + out + "_sep").exit_code == 0);
  const std::string script = corpus + "control_names_check.py";
  std::ofstream(script) << "import csv, json, sys\n"
                           "lines = open(sys.argv[1], newline='', encoding='utf-8', errors='surrogateescape').read()\n"
                           "assert lines.startswith('model,'), lines[:40]  # a plain table: the header first\n"
                           "rows = list(csv.DictReader(lines.splitlines(keepends=True)))\n"
                           "names = {'new\\nline', 'pipe|bar', 'tab\\there'}\n"
                           "assert {r['source_task'] for r in rows} == names | {'bad\\udcffutf8'}, rows\n"
                           "assert {r['model'] for r in rows} == {'m\\x1b[31m'}\n"
                           "tasks = {r['task'] for r in json.load(open(sys.argv[2], encoding='utf-8'))['rows']}\n"
                           "assert tasks == names | {'bad\\ufffdutf8'}, tasks\n";
  CHECK(std::system((std::string(WAM_PYTHON) + " " + script + " " + out + "_pairs.csv " + out + "_sep.json").c_str()) == 0);
  // predict reads those names back from the CSV (a quoted field spans lines).
  const CliResult cases = run_cli("predict --cases " + out + "_pairs.csv");
  INFO(cases.err);
  CHECK(cases.exit_code == 0);
  CHECK(printable_lines(cases.out));
  CHECK(cases.out.find("new\\nline") != std::string::npos);
}
