#include "csv_util.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <fstream>

#include "f1ope/core/error.hpp"

namespace f1ope::map::detail {

namespace {
std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',' || c == ';') {
      out.push_back(trim(cur));
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  out.push_back(trim(cur));
  while (!out.empty() && out.back().empty()) out.pop_back();  // trailing separator
  return out;
}
bool parse_double(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno != ERANGE;
}
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}
bool all_non_numeric(const std::vector<std::string>& f) {
  if (f.empty()) return false;
  for (const auto& s : f) {
    double v;
    if (parse_double(s, &v)) return false;
  }
  return true;
}
}  // namespace

CsvTable read_numeric_csv(const std::filesystem::path& path, const char* id_open, const char* id_number) {
  std::ifstream in(path);
  if (!in) F1OPE_THROW(IoError, id_open, "cannot open CSV file ", path.string());
  CsvTable t;
  std::string line, last_comment;
  int ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string s = trim(line);
    if (s.empty()) continue;
    if (s[0] == '#') {
      last_comment = s.substr(1);
      continue;
    }
    auto fields = split(s);
    if (t.rows.empty() && t.header.empty() && all_non_numeric(fields)) {
      for (auto& f : fields) t.header.push_back(lower(f));
      continue;
    }
    if (t.rows.empty() && t.header.empty() && !last_comment.empty()) {
      auto hf = split(trim(last_comment));
      if (all_non_numeric(hf) && hf.size() == fields.size()) {
        for (auto& f : hf) t.header.push_back(lower(f));
        t.header_in_comment = true;
      }
    }
    // Every row as wide as the header (or the first row): a file cut mid-line is an error, not
    // a shorter track.
    const std::size_t width = !t.header.empty() ? t.header.size() : t.rows.empty() ? fields.size() : t.rows[0].size();
    if (fields.size() != width)
      F1OPE_THROW(IoError, id_number, "CSV file ", path.string(), " line ", ln, ": ", fields.size(),
                  " column(s), expected ", width, " (truncated or malformed row)");
    std::vector<double> row(fields.size());
    for (size_t c = 0; c < fields.size(); ++c) {
      if (!parse_double(fields[c], &row[c]))
        F1OPE_THROW(IoError, id_number, "CSV file ", path.string(), " line ", ln, " column ", c + 1,
                    ": not a number: '", fields[c], "'");
    }
    t.rows.push_back(std::move(row));
    t.line_numbers.push_back(ln);
  }
  return t;
}

int find_column(const CsvTable& t, const std::vector<std::string>& names) {
  for (const auto& n : names) {
    const auto it = std::find(t.header.begin(), t.header.end(), lower(n));
    if (it != t.header.end()) return static_cast<int>(it - t.header.begin());
  }
  return -1;
}

}  // namespace f1ope::map::detail
