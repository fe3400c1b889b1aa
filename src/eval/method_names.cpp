#include "f1ope/eval/method_names.hpp"

#include <algorithm>
#include <map>
#include <utility>

namespace f1ope::eval {

namespace {

struct Known {
  const char* name;
  const char* display;
};
// Canonical order (names.md).
const Known kKnown[] = {{"simulation", "Simulation"},
                        {"nm-mse", "NM(MSE)"},
                        {"nm-ll", "NM(LL)"},
                        {"dm-mse", "DM(MSE)"},
                        {"dm-ll", "DM(LL)"},
                        {"am", "AM"},
                        {"adm", "ADM"},
                        {"nm-mse5", "NM(MSE)(5)"},
                        {"am5", "AM(5)"},
                        {"dm-ll5", "DM(LL)(5)"},
                        {"adm5", "ADM(5)"},
                        {"fqe-l2", "FQE-L2"},
                        {"fqe-dd", "FQE-DD"},
                        {"is", "IS"},
                        {"pdis", "PDIS"},
                        {"wis", "WIS"},
                        {"phwis", "PHWIS"},
                        {"hphwis", "HPHWIS"},
                        {"pdwis-c", "PDWIS(C)"},
                        {"pdwis-mean", "PDWIS(Mean)"},
                        {"pdwis-zero", "PDWIS(Zero)"},
                        {"tpdwis", "TPDWIS"},
                        {"dr-is", "DR-IS"},
                        {"dr-pdis", "DR-PDIS"},
                        {"dr-wis", "DR-WIS"},
                        {"dr-tpdwis", "DR-TPDWIS"}};

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

}  // namespace

std::string family_name(Family f) {
  switch (f) {
    case Family::kSimulation: return "Simulation";
    case Family::kModelBased: return "Model-based";
    case Family::kFqe: return "FQE";
    case Family::kIs: return "IS";
    case Family::kDr: return "DR";
    default: return "Other";
  }
}

Family family_of(const std::string& m) {
  if (m == "simulation") return Family::kSimulation;
  if (starts_with(m, "nm-") || starts_with(m, "dm-") || m == "am" || m == "adm" || m == "am5" || m == "adm5")
    return Family::kModelBased;
  if (starts_with(m, "fqe-")) return Family::kFqe;
  if (starts_with(m, "dr-")) return Family::kDr;
  static const char* const is_family[] = {"is",      "pdis",       "wis",        "phwis", "hphwis",
                                          "pdwis-c", "pdwis-mean", "pdwis-zero", "tpdwis"};
  for (const char* n : is_family)
    if (m == n) return Family::kIs;
  return Family::kOther;
}

std::string method_display_name(const std::string& m) {
  for (const Known& k : kKnown)
    if (m == k.name) return k.display;
  return m;
}

int canonical_method_index(const std::string& m) {
  for (std::size_t i = 0; i < std::size(kKnown); ++i)
    if (m == kKnown[i].name) return static_cast<int>(i);
  return -1;
}

std::vector<std::string> report_method_order(const std::vector<std::string>& methods) {
  std::vector<std::string> distinct;
  for (const auto& m : methods)
    if (std::find(distinct.begin(), distinct.end(), m) == distinct.end()) distinct.push_back(m);
  // Sort key: (family, known first by canonical index, then appearance).
  std::vector<std::pair<std::pair<int, long>, std::string>> keyed;
  const long n_known = static_cast<long>(std::size(kKnown));
  for (std::size_t i = 0; i < distinct.size(); ++i) {
    const int c = canonical_method_index(distinct[i]);
    keyed.push_back({{static_cast<int>(family_of(distinct[i])), c >= 0 ? c : n_known + static_cast<long>(i)},
                     distinct[i]});
  }
  std::stable_sort(keyed.begin(), keyed.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (auto& k : keyed) out.push_back(std::move(k.second));
  return out;
}

}  // namespace f1ope::eval
