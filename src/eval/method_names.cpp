// Family, display name and report order of a method name: views over the method registry
// (registry.hpp), so a registered method is never filed under "Other".
#include "f1ope/eval/method_names.hpp"

#include <algorithm>
#include <tuple>
#include <utility>

#include "f1ope/eval/registry.hpp"

namespace f1ope::eval {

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
  const MethodInfo* info = lookup_method(m);
  return info ? info->family : Family::kOther;
}

std::string method_display_name(const std::string& m) {
  const MethodInfo* info = lookup_method(m);
  return info ? info->display : m;
}

int canonical_method_index(const std::string& m) {
  const std::vector<const MethodInfo*> all = registered_methods();
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all[i]->name == m) return static_cast<int>(i);
  return -1;
}

std::vector<std::string> report_method_order(const std::vector<std::string>& methods) {
  std::vector<std::string> distinct;
  for (const auto& m : methods)
    if (std::find(distinct.begin(), distinct.end(), m) == distinct.end()) distinct.push_back(m);
  // Sort key: (family, registered first by report position, then appearance).
  std::vector<std::pair<std::tuple<int, long>, std::string>> keyed;
  const long n_known = static_cast<long>(registered_methods().size());
  for (std::size_t i = 0; i < distinct.size(); ++i) {
    const int c = canonical_method_index(distinct[i]);
    keyed.push_back({{static_cast<int>(family_of(distinct[i])), c >= 0 ? c : n_known + static_cast<long>(i)},
                     distinct[i]});
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (auto& k : keyed) out.push_back(std::move(k.second));
  return out;
}

}  // namespace f1ope::eval
