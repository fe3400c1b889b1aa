#include "support/test_util.hpp"

#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace f1ope::test {

namespace fs = std::filesystem;

fs::path test_data_path(const std::string& rel) { return fs::path(F1OPE_TEST_DATA_DIR) / rel; }
fs::path source_path(const std::string& rel) { return fs::path(F1OPE_SOURCE_DIR) / rel; }

fs::path shared_path(const std::string& rel) {
  const char* env = std::getenv("F1OPE_SHARED_DIR");
  const fs::path root = env ? fs::path(env) : fs::path(F1OPE_SHARED_DIR);
  const fs::path p = root / rel;
  return fs::exists(p) ? p : fs::path();
}

fs::path temp_dir(const std::string& tag) {
  static int counter = 0;
  const fs::path p = fs::temp_directory_path() /
                     ("f1ope_test_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

CliResult run_cli(const std::string& args) {
  const fs::path dir = temp_dir("cli");
  const fs::path out = dir / "out.txt", err = dir / "err.txt";
  const std::string cmd = std::string("\"") + F1OPE_CLI_PATH + "\" " + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

}  // namespace f1ope::test
