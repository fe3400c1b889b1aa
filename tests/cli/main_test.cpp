// f1ope_cli's entry point: usage errors exit with code 2 and an error id (not CLI11's own
// 101-127 codes); --help and --version exit 0; library errors map to 2 / 3 / 4 as the README says.
#include <gtest/gtest.h>

#include <string>

#include "support/test_util.hpp"

using f1ope::test::run_cli;

TEST(CliMain, UsageErrorsExitTwoWithAnId) {
  const char* cases[] = {
      "",                                    // no subcommand (CLI11 RequiredError, 106)
      "no-such-command",                     // unknown subcommand (ExtrasError, 109)
      "map info --no-such-flag",             // unknown option
      "map info --map",                      // option without its argument (ArgumentMismatch)
      "map scan --map a.yaml --beams abc",   // value of the wrong type (ConversionError, 101)
  };
  for (const char* args : cases) {
    const auto r = run_cli(args);
    EXPECT_EQ(r.exit_code, 2) << "f1ope_cli " << args << "\n" << r.err;
    EXPECT_NE(r.err.find("[f1ope.cli.E1612] usage: "), std::string::npos) << "f1ope_cli " << args << "\n" << r.err;
    EXPECT_NE(r.err.find("--help"), std::string::npos) << r.err;
  }
}

TEST(CliMain, HelpAndVersionExitZero) {
  auto r = run_cli("--help");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("estimate"), std::string::npos) << r.out;
  r = run_cli("map --help");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("--version");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(r.out.empty());
}

TEST(CliMain, LibraryErrorsKeepTheirExitCodes) {
  auto r = run_cli("map info --map /nonexistent/map.yaml");  // IoError map.E101
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("[f1ope.map.E101]"), std::string::npos) << r.err;
  r = run_cli("map generate --seed 1 --out /tmp/f1ope_not_a_yaml.txt");  // ConfigError cli.E101
  EXPECT_EQ(r.exit_code, 2) << r.err;
}
