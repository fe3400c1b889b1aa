// The error-id catalogue (docs/errors.md) against the code: every id `module.ENNN` that src/,
// include/, apps/ or python/ raise or mention has exactly one row (cause and fix), and an id means
// one thing. "One meaning" is checked as:
//   - one home: all sites that raise an id (the id outside comments) are in one source file, and
//   - one error class: every F1OPE_THROW site of an id throws the same class (IoError, ...);
//     an id handed to a helper (fail("data.E103", ...)) counts as a site without a class.
// Rows for ids that no code mentions are stale and fail too. The checker runs first on a
// synthetic tree, so each rule is shown to fail when broken.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support/test_util.hpp"

namespace fs = std::filesystem;

namespace {

struct Site {
  std::string file;    ///< relative to the scanned root
  int line = 0;
  std::string cls;     ///< exception class of an F1OPE_THROW site, "" for a helper argument
  bool in_comment = false;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// Blanks C/C++ comments (newlines kept, so line numbers stay), leaving string literals intact.
std::string strip_cpp_comments(const std::string& s) {
  std::string out = s;
  enum { kCode, kLine, kBlock, kStr, kChr } st = kCode;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i], n = i + 1 < s.size() ? s[i + 1] : '\0';
    switch (st) {
      case kCode:
        if (c == '/' && n == '/') st = kLine, out[i] = ' ';
        else if (c == '/' && n == '*') st = kBlock, out[i] = ' ';
        else if (c == '"') st = kStr;
        else if (c == '\'' && !(i > 0 && std::isalnum(static_cast<unsigned char>(s[i - 1])))) st = kChr;
        break;
      case kLine:
        if (c == '\n') st = kCode; else out[i] = ' ';
        break;
      case kBlock:
        if (c == '*' && n == '/') { out[i] = out[i + 1] = ' '; ++i; st = kCode; }
        else if (c != '\n') out[i] = ' ';
        break;
      case kStr:
        if (c == '\\') ++i;
        else if (c == '"' || c == '\n') st = kCode;
        break;
      case kChr:
        if (c == '\\') ++i;
        else if (c == '\'' || c == '\n') st = kCode;
        break;
    }
  }
  return out;
}

// Blanks Python '#' comments outside string literals (single-line strings; triple quotes are text).
std::string strip_py_comments(const std::string& s) {
  std::string out = s;
  char quote = 0;
  bool comment = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '\n') { comment = false; quote = 0; continue; }
    if (comment) { out[i] = ' '; continue; }
    if (quote) {
      if (c == '\\') ++i;
      else if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#') {
      comment = true;
      out[i] = ' ';
    }
  }
  return out;
}

bool scanned_file(const fs::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".py" || ext == ".pyi") {
    const std::string name = p.filename().string();
    return name.rfind("test_", 0) != 0 && name.find("_test.py") == std::string::npos;
  }
  return ext == ".cpp" || ext == ".hpp" || ext == ".h" || ext == ".cc";
}

/// Every id occurrence under root/{dirs}, skipping tests/ folders and test files.
std::map<std::string, std::vector<Site>> scan_tree(const fs::path& root, const std::vector<std::string>& dirs) {
  static const std::regex id_re(R"(\b([a-z][a-z0-9_]*\.E[0-9]{3,4})\b)");
  static const std::regex throw_re(R"(F1OPE_THROW\(\s*(\w+)\s*,\s*$)");
  std::map<std::string, std::vector<Site>> ids;
  for (const std::string& d : dirs) {
    if (!fs::is_directory(root / d)) continue;
    for (auto it = fs::recursive_directory_iterator(root / d); it != fs::recursive_directory_iterator(); ++it) {
      if (it->is_directory() && (it->path().filename() == "tests" || it->path().filename().string()[0] == '.')) {
        it.disable_recursion_pending();
        continue;
      }
      if (!it->is_regular_file() || !scanned_file(it->path())) continue;
      const std::string text = read_text(it->path());
      const bool py = it->path().extension().string().rfind(".py", 0) == 0;
      const std::string code = py ? strip_py_comments(text) : strip_cpp_comments(text);
      const std::string rel = fs::relative(it->path(), root).generic_string();
      for (auto m = std::sregex_iterator(text.begin(), text.end(), id_re); m != std::sregex_iterator(); ++m) {
        const std::size_t pos = static_cast<std::size_t>(m->position(0));
        Site s;
        s.file = rel;
        s.line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
        s.in_comment = code.compare(pos, m->length(0), m->str(0)) != 0;
        if (!s.in_comment && pos > 0 && code[pos - 1] == '"') {
          const std::size_t from = pos > 81 ? pos - 81 : 0;
          std::smatch t;
          const std::string before = code.substr(from, pos - 1 - from);
          if (std::regex_search(before, t, throw_re)) s.cls = t[1];
        }
        ids[m->str(1)].push_back(s);
      }
    }
  }
  return ids;
}

struct DocRow {
  int line = 0;
  std::string cause, fix;
};

/// Rows "| `module.ENNN` | cause | fix |" of docs/errors.md; a second row for an id is a problem.
std::map<std::string, DocRow> parse_doc(const std::string& text, std::vector<std::string>* problems) {
  static const std::regex row_re(R"(^\|\s*`([a-z][a-z0-9_]*\.E[0-9]{3,4})`\s*\|([^|]*)\|(.*)\|\s*$)");
  std::map<std::string, DocRow> rows;
  std::istringstream in(text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    std::smatch m;
    if (!std::regex_match(line, m, row_re)) continue;
    auto trim = [](std::string s) {
      s.erase(0, s.find_first_not_of(" \t"));
      s.erase(s.find_last_not_of(" \t") + 1);
      return s;
    };
    DocRow r{n, trim(m[2]), trim(m[3])};
    if (r.cause.empty() || r.fix.empty())
      problems->push_back("docs/errors.md:" + std::to_string(n) + ": " + m[1].str() + " needs a cause and a fix");
    if (!rows.emplace(m[1], r).second)
      problems->push_back("docs/errors.md:" + std::to_string(n) + ": second row for " + m[1].str() + " (first at line " +
                          std::to_string(rows[m[1]].line) + ")");
  }
  return rows;
}

std::string where(const Site& s) { return s.file + ":" + std::to_string(s.line); }

/// All rule violations, one line each, naming the id and the places.
std::vector<std::string> check(const std::map<std::string, std::vector<Site>>& ids, const std::string& doc) {
  std::vector<std::string> problems;
  const std::map<std::string, DocRow> rows = parse_doc(doc, &problems);
  for (const auto& [id, sites] : ids) {
    if (!rows.count(id)) problems.push_back(id + " (" + where(sites.front()) + ") has no row in docs/errors.md");
    std::map<std::string, const Site*> files, classes;
    for (const Site& s : sites) {
      if (s.in_comment) continue;
      files.emplace(s.file, &s);
      if (!s.cls.empty()) classes.emplace(s.cls, &s);
    }
    if (files.size() > 1) {
      std::string msg = id + " is raised in " + std::to_string(files.size()) + " files (one home per id):";
      for (const auto& f : files) msg += " " + where(*f.second);
      problems.push_back(msg);
    }
    if (classes.size() > 1) {
      std::string msg = id + " throws different error classes:";
      for (const auto& c : classes) msg += " " + c.first + " at " + where(*c.second);
      problems.push_back(msg);
    }
  }
  for (const auto& [id, row] : rows)
    if (!ids.count(id))
      problems.push_back("docs/errors.md:" + std::to_string(row.line) + ": " + id + " is not used by the code (stale row)");
  return problems;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

const std::vector<std::string> kDirs = {"src", "include", "apps", "python"};

TEST(ErrorIds, CheckerFindsEachKindOfProblem) {
  const fs::path root = f1ope::test::temp_dir("error_ids");
  write(root / "src/a.cpp",
        "// mentions map.E777 in a comment only\n"
        "void f() { F1OPE_THROW(IoError, \"map.E001\", \"x\"); }\n"
        "void g() { F1OPE_THROW(ConfigError, \"map.E001\", \"y\"); }\n"  // other class
        "void h() { fail(\"map.E002\", \"z\"); }\n"
        "const char* s = \"// not a comment map.E003\";\n");
  write(root / "src/b.cpp", "void k() { F1OPE_THROW(IoError, \"map.E002\", \"w\"); }\n");  // second home
  write(root / "python/f1ope/io.py", "raise ImportError_(\"io.E004 bad\")  # io.E005 in a comment\n");
  write(root / "python/tests/test_io.py", "assert 'io.E006' in msg\n");  // test files are not scanned
  const auto ids = scan_tree(root, kDirs);
  ASSERT_EQ(ids.size(), 6u) << "ids: map.E001 E002 E003 E777, io.E004 E005";
  EXPECT_TRUE(ids.at("map.E777").front().in_comment);
  EXPECT_FALSE(ids.at("map.E003").front().in_comment);
  EXPECT_TRUE(ids.at("io.E005").front().in_comment);
  EXPECT_EQ(ids.at("map.E001").front().cls, "IoError");
  EXPECT_EQ(ids.at("map.E002").front().cls, "");

  const std::string doc =
      "| Id | Cause | Fix |\n|---|---|---|\n"
      "| `map.E001` | c | f |\n| `map.E002` | c | f |\n| `map.E003` | c | f |\n| `map.E777` | c | f |\n"
      "| `io.E004` | c | f |\n| `io.E005` | c |  |\n| `io.E004` | c | f |\n| `io.E900` | c | f |\n";
  const std::string got = joined(check(ids, doc));
  EXPECT_NE(got.find("map.E001 throws different error classes: ConfigError at src/a.cpp:3 IoError at src/a.cpp:2"),
            std::string::npos) << got;
  EXPECT_NE(got.find("map.E002 is raised in 2 files"), std::string::npos) << got;
  EXPECT_NE(got.find("io.E005 needs a cause and a fix"), std::string::npos) << got;
  EXPECT_NE(got.find("second row for io.E004"), std::string::npos) << got;
  EXPECT_NE(got.find("io.E900 is not used by the code"), std::string::npos) << got;
  EXPECT_EQ(got.find("map.E003"), std::string::npos) << got;
  EXPECT_EQ(got.find("io.E006"), std::string::npos) << got;
  EXPECT_EQ(check(ids, doc).size(), 5u) << got;

  const std::string undocumented = joined(check(ids, "| `map.E001` | c | f |\n"));
  EXPECT_NE(undocumented.find("map.E777 (src/a.cpp:1) has no row in docs/errors.md"), std::string::npos) << undocumented;
}

TEST(ErrorIds, CodeBaseIdsAreUniqueAndDocumented) {
  const fs::path root = f1ope::test::source_path("");
  const fs::path doc = root / "docs" / "errors.md";
  ASSERT_TRUE(fs::exists(doc)) << doc;
  const auto ids = scan_tree(root, kDirs);
  ASSERT_GT(ids.size(), 200u) << "the scan found too few ids under " << root;
  const std::vector<std::string> problems = check(ids, read_text(doc));
  EXPECT_TRUE(problems.empty()) << problems.size() << " problem(s):\n" << joined(problems);
}

}  // namespace
