// Internal CSV helpers of the map module (not installed): comment/header-tolerant numeric tables.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace f1ope::map::detail {

struct CsvTable {
  std::vector<std::string> header;            ///< lower-case column names (empty if none)
  std::vector<std::vector<double>> rows;      ///< numeric rows
  std::vector<int> line_numbers;              ///< 1-based source line of each row
  bool header_in_comment = false;
};

/// Reads a ',' or ';' separated numeric table. '#' lines are comments, except that a '#' line
/// directly before the first data row that holds non-numeric names is taken as the header (TUM
/// style "# x_m;y_m;..."). A first non-comment line with non-numeric fields is the header.
/// Throws IoError "<id_open>" if unreadable, "<id_number>" naming line/column on a bad number.
CsvTable read_numeric_csv(const std::filesystem::path& path, const char* id_open, const char* id_number);

/// Index of the first header name in `names` (case-insensitive exact match), or -1.
int find_column(const CsvTable& t, const std::vector<std::string>& names);

}  // namespace f1ope::map::detail
