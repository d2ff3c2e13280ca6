#pragma once
// Runs the wam-separability executable and captures its exit code, stdout and stderr.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

struct CliResult {
  int exit_code = -1;
  std::string out, err;
};

inline std::string read_whole_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// `args` is appended to the executable's path as shell words (quote them yourself); `prefix` goes
// before the path (environment assignments, a wrapper such as `timeout 30`).
inline CliResult run_cli(const std::string& args, const std::string& prefix = "") {
  const std::string stem = std::string(WAM_BINARY_DIR) + "/cli_run_" + std::to_string(::getpid());
  const std::string command = prefix + std::string(WAM_CLI) + " " + args + " > " + stem + ".out 2> " + stem + ".err";
  const int status = std::system(command.c_str());
  CliResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.out = read_whole_file(stem + ".out");
  result.err = read_whole_file(stem + ".err");
  std::remove((stem + ".out").c_str());
  std::remove((stem + ".err").c_str());
  return result;
}

inline int count_lines(const std::string& text) {
  int lines = 0;
  for (char c : text) lines += c == '\n';
  return lines;
}

// An empty folder WAM_BINARY_DIR/name for a test's files (removed first if it exists).
inline std::string fresh_test_dir(const std::string& name) {
  const std::string dir = std::string(WAM_BINARY_DIR) + "/" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}
